# The plantstereo node set, included by robot.launch.yaml, replay.launch.yaml and demo.launch.yaml:
# registration of the Mech-Mind depth, stereo matching, clouds, online evaluation, and the Rerun stream.
# Paths go through $(find-pkg-share plantstereo): the same text works from an install (scripts/install)
# and from the checkout (target/ament, laid out by scripts/build), with `launch` and with `ros2 launch`.
launch:
- arg: {name: out, default: out, description: "Folder for recordings and PLY clouds"}
- arg: {name: rerun, default: "--connect", description: "rerun_node sink arguments (--connect URL, --save FILE)"}
- arg: {name: calibration, default: "", description: "Mech-Mind → ZED calibration file; empty: use /tf_static"}
- arg: {name: eval_slop, default: "0.03", description: "Seconds between a stereo and a registered stamp that eval still pairs"}
- arg: {name: depth_delay, default: "0.0", description: "Seconds the depth camera's stamps lag its exposure (eval subtracts it before pairing)"}
- arg: {name: drivers, default: "zed5,mecheye2.3", description: "Driver releases whose topics to read: zed5 (zed-ros2-wrapper 5.1+) or zed4 (4.x–5.0), mecheye2.3 (Mech-Eye SDK 2.3.4+) or mecheye2.0"}
- node:
    pkg: plantstereo
    exec: register
    name: register
    param:
    - from: $(find-pkg-share plantstereo)/config/nodes.yaml
    - {name: calibration_file, value: $(var calibration)}
    - {name: drivers, value: $(var drivers)}
- node:
    pkg: plantstereo
    exec: stereo
    name: stereo
    param:
    - from: $(find-pkg-share plantstereo)/config/nodes.yaml
    - {name: drivers, value: $(var drivers)}
- node:
    pkg: plantstereo
    exec: cloud
    name: cloud
    param:
    - from: $(find-pkg-share plantstereo)/config/nodes.yaml
    - {name: ply_dir, value: $(var out)/clouds}
    - {name: drivers, value: $(var drivers)}
- node:
    pkg: plantstereo
    exec: eval
    name: eval
    param:
    - from: $(find-pkg-share plantstereo)/config/nodes.yaml
    - {name: slop, value: $(var eval_slop)}
    - {name: depth_delay, value: $(var depth_delay)}
- node:
    pkg: plantstereo
    exec: rerun_node
    name: rerun_node
    args: $(var rerun)
    param:
    - {name: drivers, value: $(var drivers)}
