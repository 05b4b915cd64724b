# On the robot: the ZED (zed-ros2-wrapper, namespace /zed/zed_node) and Mech-Eye drivers are running;
# this starts every plantstereo node on their topics and streams to a Rerun viewer.
#   launch launch_configs/robot.yaml [calibration:=mech_to_zed.yaml] [rerun:="--connect rerun+http://HOST:9876/proxy"]
launch:
- arg: {name: calibration, default: ""}
- arg: {name: out, default: out}
- arg: {name: rerun, default: "--connect"}
- include:
    file: nodes.yaml
    arg:
    - {name: out, value: $(var out)}
    - {name: rerun, value: $(var rerun)}
    - {name: calibration, value: $(var calibration)}
