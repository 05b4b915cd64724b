# On the robot: the ZED (zed-ros2-wrapper, node /zed/zed_node) and Mech-Eye drivers are running; this
# starts every plantstereo node on their topics and streams to a Rerun viewer. Defaults follow the current
# releases (zed-ros2-wrapper 5.1+ with video.publish_left_right:=true, Mech-Eye ROS 2 interface for SDK
# 2.3.4+); drivers:=zed4,mecheye2.0 selects the legacy topic names. docs/robot.md.
#   launch launch_configs/robot.launch.yaml [drivers:=zed4,mecheye2.0] [calibration:=mech_to_zed.yaml]
#                                    [check:=true | refine:=true]
#                                    [rerun_connect:=rerun+http://HOST:9876/proxy | rerun_serve_web:=true rerun_bind:=0.0.0.0]
#                                    [rerun_save:=/data/rerun rerun_max_file_mb:=256]
launch:
- arg: {name: calibration, default: "", description: "Mech-Mind → ZED calibration file; empty: use the tf tree"}
- arg: {name: drivers, default: "zed5,mecheye2.3", description: "zed5 | zed4, mecheye2.3 | mecheye2.0"}
# The Mech-Eye interface stamps depth at publish time, after capture and processing: eval pairs each
# registered frame with the stereo frame nearest its stamp minus depth_delay, within eval_slop.
- arg: {name: depth_delay, default: "0.5"}
- arg: {name: eval_slop, default: "1.0"}
# Registration check / online refinement (docs/registration.md): a still plant, so a
# depth image is checked against the ZED frame within check_slop of its stamp minus depth_delay.
# Stereo over where the depth camera looks, every pixel filled (docs/stereo.md).
- arg: {name: roi, default: auto, description: "auto | full | [x, y, width, height]"}
- arg: {name: dense, default: "true", description: "stereo fills every pixel; /plantstereo/stereo/confidence marks the matched ones"}
- arg: {name: check, default: "false"}
- arg: {name: refine, default: "false"}
- arg: {name: check_slop, default: "0.2"}
- arg: {name: out, default: out}
# PLY files pile up for as long as the robot runs: none unless asked (e.g. ply_every:=30).
- arg: {name: ply_every, default: "0", description: "Write every Nth cloud as a PLY into OUT/clouds; 0: none"}
- arg: {name: rerun_connect, default: "", description: "Rerun viewer URL; nothing set: the local viewer"}
- arg: {name: rerun_save, default: "", description: "FILE.rrd, or a folder of rotating files"}
- arg: {name: rerun_max_file_mb, default: "0", description: "Folder recording: begin a new file at this size (MB; e.g. 256); 0: never"}
- arg: {name: rerun_serve, default: "false", description: "Serve the stream for viewers on the network"}
- arg: {name: rerun_serve_web, default: "false", description: "Also serve the web viewer (port 9090) for a browser or tablet"}
- arg: {name: rerun_bind, default: "127.0.0.1", description: "Address rerun_serve and rerun_serve_web listen on"}
- include:
    file: $(find-pkg-share plantstereo)/launch/nodes.launch.yaml
    arg:
    - {name: out, value: $(var out)}
    - {name: ply_every, value: $(var ply_every)}
    - {name: rerun_connect, value: $(var rerun_connect)}
    - {name: rerun_save, value: $(var rerun_save)}
    - {name: rerun_serve, value: $(var rerun_serve)}
    - {name: rerun_serve_web, value: $(var rerun_serve_web)}
    - {name: rerun_max_file_mb, value: $(var rerun_max_file_mb)}
    - {name: rerun_bind, value: $(var rerun_bind)}
    - {name: calibration, value: $(var calibration)}
    - {name: drivers, value: $(var drivers)}
    - {name: depth_delay, value: $(var depth_delay)}
    - {name: eval_slop, value: $(var eval_slop)}
    - {name: check, value: $(var check)}
    - {name: refine, value: $(var refine)}
    - {name: check_slop, value: $(var check_slop)}
    - {name: roi, value: $(var roi)}
    - {name: dense, value: $(var dense)}
