# On the robot: the ZED (zed-ros2-wrapper, node /zed/zed_node) and Mech-Eye drivers are running; this
# starts every plantstereo node on their topics and streams to a Rerun viewer. Defaults follow the current
# releases (zed-ros2-wrapper 5.1+ with video.publish_left_right:=true, Mech-Eye ROS 2 interface for SDK
# 2.3.4+); drivers:=zed4,mecheye2.0 selects the legacy topic names. README "On the robot".
#   launch launch_configs/robot.launch.yaml [drivers:=zed4,mecheye2.0] [calibration:=mech_to_zed.yaml]
#                                    [rerun:="--connect rerun+http://HOST:9876/proxy"]
launch:
- arg: {name: calibration, default: "", description: "Mech-Mind → ZED calibration file; empty: use the tf tree"}
- arg: {name: drivers, default: "zed5,mecheye2.3", description: "zed5 | zed4, mecheye2.3 | mecheye2.0"}
# The Mech-Eye interface stamps depth at publish time, after capture and processing: eval pairs each
# registered frame with the stereo frame nearest its stamp minus depth_delay, within eval_slop.
- arg: {name: depth_delay, default: "0.5"}
- arg: {name: eval_slop, default: "1.0"}
- arg: {name: out, default: out}
- arg: {name: rerun, default: "--connect"}
- include:
    file: $(find-pkg-share plantstereo)/launch/nodes.launch.yaml
    arg:
    - {name: out, value: $(var out)}
    - {name: rerun, value: $(var rerun)}
    - {name: calibration, value: $(var calibration)}
    - {name: drivers, value: $(var drivers)}
    - {name: depth_delay, value: $(var depth_delay)}
    - {name: eval_slop, value: $(var eval_slop)}
