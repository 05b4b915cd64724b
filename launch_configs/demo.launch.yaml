# The main job: a simulated plant scene published live on the real driver topics, through every node,
# recorded for Rerun. Ends when the simulator has published its frames.
#   launch launch_configs/demo.launch.yaml [out:=out] [frames:=30] [scene:=my_scene.yaml] [roi:=full]
#   ros2 launch plantstereo demo.launch.yaml            (after scripts/install PREFIX; . PREFIX/setup.sh)
launch:
- arg: {name: out, default: out}
- arg: {name: frames, default: "30", description: "Frame sets the simulator publishes"}
- arg: {name: rate, default: "2", description: "ZED frames per second"}
- arg: {name: rrd_footer, default: "true", description: "End demo.rrd with rerun's chunk manifest (held in memory until the end: fine for short runs); false for long runs"}
- arg: {name: scene, default: $(find-pkg-share plantstereo)/config/demo_scene.yaml, description: "Scene file of the simulator (zed.publish picks the driver's resolution)"}
- arg: {name: roi, default: auto, description: "auto | full | [x, y, width, height] (register and stereo)"}
- arg: {name: rerun_save, default: $(var out)/demo.rrd, description: "FILE.rrd, or a folder of files that rotate (rerun_max_file_mb)"}
- arg: {name: rerun_max_file_mb, default: "0", description: "Folder recording: begin a new file at this size (MB); 0: never"}
- arg: {name: rerun_exact, default: "false", description: "Record exact images and whole clouds (demo.rrd grows ~8x)"}
- arg: {name: rerun_jpeg_quality, default: "90"}
- arg: {name: rerun_view_points, default: "0", description: "Cloud points shown; 0: 12 000"}
- arg: {name: rerun_image_every, default: "1"}
- arg: {name: rerun_cloud_every, default: "1"}
- arg: {name: rerun_serve_web, default: "false", description: "Also serve the web viewer on http://127.0.0.1:9090"}
- arg: {name: check, default: "false", description: "register measures its registration error against the ZED on /plantstereo/registered/check"}
- arg: {name: pace, default: "", description: "Topic to wait for after each frame (e.g. /plantstereo/stereo/disparity): every frame is processed however slow the machine; empty: the rate alone"}
- include:
    file: $(find-pkg-share plantstereo)/launch/nodes.launch.yaml
    arg:
    - {name: out, value: $(var out)}
    - {name: rerun_save, value: $(var rerun_save)}
    - {name: rerun_max_file_mb, value: $(var rerun_max_file_mb)}
    - {name: rerun_footer, value: $(var rrd_footer)}
    - {name: dense, value: "true"}
    - {name: roi, value: $(var roi)}
    - {name: check, value: $(var check)}
    - {name: rerun_exact, value: $(var rerun_exact)}
    - {name: rerun_jpeg_quality, value: $(var rerun_jpeg_quality)}
    - {name: rerun_view_points, value: $(var rerun_view_points)}
    - {name: rerun_image_every, value: $(var rerun_image_every)}
    - {name: rerun_cloud_every, value: $(var rerun_cloud_every)}
    - {name: rerun_serve_web, value: $(var rerun_serve_web)}
- node:
    pkg: plantstereo
    exec: sim
    name: sim
    args: --scene $(var scene) live --count $(var frames) --rate $(var rate) --pace=$(var pace)
    on_exit: shutdown
