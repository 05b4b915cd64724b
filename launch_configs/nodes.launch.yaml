# The plantstereo node set, included by robot.launch.yaml, replay.launch.yaml and demo.launch.yaml:
# registration of the Mech-Mind depth, stereo matching, clouds, online evaluation, and the Rerun stream.
# Paths go through $(find-pkg-share plantstereo): the same text works from an install (scripts/install)
# and from the checkout (target/ament, laid out by scripts/build), with `launch` and with `ros2 launch`.
launch:
- arg: {name: out, default: out, description: "Folder for recordings and PLY clouds"}
- arg: {name: ply_every, default: "10", description: "The cloud node writes every Nth cloud as a PLY into OUT/clouds (never removed); 0: none"}
- arg: {name: rerun_connect, default: "", description: "Rerun viewer URL to stream to (e.g. rerun+http://HOST:9876/proxy); with no sink set: the local viewer"}
- arg: {name: rerun_save, default: "", description: "Record to FILE.rrd, or to a folder of files that rotate (rerun_max_file_mb, rerun_max_file_s); empty: none"}
- arg: {name: rerun_max_file_mb, default: "0", description: "Folder recording: begin a new file at this size (MB); 0: never"}
- arg: {name: rerun_max_file_s, default: "0", description: "Folder recording: begin a new file after this many seconds; 0: never"}
- arg: {name: rerun_exact, default: "false", description: "Record exact images (RGB, float depth and disparity) and whole clouds instead of JPEG, 16-bit PNG and clouds thinned for viewing"}
- arg: {name: rerun_jpeg_quality, default: "90", description: "JPEG quality of the recorded colour image (1-100)"}
- arg: {name: rerun_view_points, default: "0", description: "Clouds are thinned to this many points for viewing; 0: 12 000 (with rerun_exact: all)"}
- arg: {name: rerun_image_every, default: "1", description: "Log every Nth image of each image entity"}
- arg: {name: rerun_cloud_every, default: "1", description: "Log every Nth cloud of each cloud"}
- arg: {name: rerun_footer, default: "false", description: "End the .rrd with rerun's chunk manifest (held in memory until the end: short runs only)"}
- arg: {name: rerun_serve, default: "false", description: "Serve the stream over gRPC for viewers on the network (port 9876)"}
- arg: {name: rerun_serve_web, default: "false", description: "Also serve rerun's web viewer for a browser (port 9090; implies rerun_serve)"}
- arg: {name: rerun_bind, default: "127.0.0.1", description: "Address rerun_serve and rerun_serve_web listen on (0.0.0.0: every interface)"}
- arg: {name: calibration, default: "", description: "Mech-Mind → ZED calibration file; empty: use /tf_static"}
- arg: {name: eval_slop, default: "0.03", description: "Seconds between a stereo and a registered stamp that eval still pairs"}
- arg: {name: depth_delay, default: "0.0", description: "Seconds the depth camera's stamps lag its exposure (eval subtracts it before pairing)"}
- arg: {name: drivers, default: "zed5,mecheye2.3", description: "Driver releases whose topics to read: zed5 (zed-ros2-wrapper 5.1+) or zed4 (4.x–5.0), mecheye2.3 (Mech-Eye SDK 2.3.4+) or mecheye2.0"}
- arg: {name: roi, default: auto, description: "Window of ZED-left that register and stereo cover: auto (where the depth camera's pixels land), full, or [x, y, width, height]"}
- arg: {name: dense, default: "false", description: "stereo fills every pixel (/plantstereo/stereo/confidence says which were matched)"}
- arg: {name: check, default: "false", description: "register measures its registration error against the ZED (/plantstereo/registered/check); stereo then matches densely"}
- arg: {name: refine, default: "false", description: "register also corrects the depth camera → ZED-left transform online (implies check)"}
- arg: {name: check_slop, default: "0.02", description: "Seconds between a depth image's exposure (stamp − depth_delay) and the ZED frame it is checked against"}
- node:
    pkg: plantstereo
    exec: register
    name: register
    param:
    - from: $(find-pkg-share plantstereo)/config/nodes.yaml
    - {name: calibration_file, value: $(var calibration)}
    - {name: drivers, value: $(var drivers)}
    - {name: check, value: $(var check)}
    - {name: refine, value: $(var refine)}
    - {name: check_slop, value: $(var check_slop)}
    - {name: depth_delay, value: $(var depth_delay)}
    - {name: roi, value: $(var roi)}
- node:
    pkg: plantstereo
    exec: stereo
    name: stereo
    param:
    - from: $(find-pkg-share plantstereo)/config/nodes.yaml
    - {name: drivers, value: $(var drivers)}
    - {name: roi, value: $(var roi)}
    # The check compares with matched disparities only (/plantstereo/stereo/confidence). $(or a b) is
    # launch's boolean substitution (launch/substitutions/boolean_substitution.py, Iron and later).
    - {name: dense, value: $(or $(var dense) $(or $(var check) $(var refine)))}
- node:
    pkg: plantstereo
    exec: cloud
    name: cloud
    param:
    - from: $(find-pkg-share plantstereo)/config/nodes.yaml
    - {name: ply_dir, value: $(var out)/clouds}
    - {name: ply_every, value: $(var ply_every)}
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
    param:
    - {name: drivers, value: $(var drivers)}
    - {name: connect, value: $(var rerun_connect)}
    - {name: save, value: $(var rerun_save)}
    - {name: save_footer, value: $(var rerun_footer)}
    - {name: serve, value: $(var rerun_serve)}
    - {name: serve_web, value: $(var rerun_serve_web)}
    - {name: bind, value: $(var rerun_bind)}
    - {name: max_file_mb, value: $(var rerun_max_file_mb)}
    - {name: max_file_s, value: $(var rerun_max_file_s)}
    - {name: exact, value: $(var rerun_exact)}
    - {name: jpeg_quality, value: $(var rerun_jpeg_quality)}
    - {name: view_points, value: $(var rerun_view_points)}
    - {name: image_every, value: $(var rerun_image_every)}
    - {name: cloud_every, value: $(var rerun_cloud_every)}
