# A recorded bag (real drivers or the simulator) through every node, streamed to a Rerun viewer.
#   launch launch_configs/replay.launch.yaml bag:=BAG [rate:=1.0] [rerun_save:=out/replay.rrd]
launch:
- arg: {name: bag}
- arg: {name: rate, default: "1.0"}
- arg: {name: out, default: out}
- arg: {name: rerun_connect, default: "", description: "Rerun viewer URL; nothing set: the local viewer"}
- arg: {name: rerun_save, default: "", description: ".rrd file to record to"}
- arg: {name: rerun_serve, default: "false", description: "Serve the stream for viewers on the network"}
- arg: {name: rerun_bind, default: "127.0.0.1", description: "Address rerun_serve listens on"}
- include:
    file: $(find-pkg-share plantstereo)/launch/nodes.launch.yaml
    arg:
    - {name: out, value: $(var out)}
    - {name: rerun_connect, value: $(var rerun_connect)}
    - {name: rerun_save, value: $(var rerun_save)}
    - {name: rerun_serve, value: $(var rerun_serve)}
    - {name: rerun_bind, value: $(var rerun_bind)}
- node:
    pkg: plantstereo
    exec: bag
    name: player
    args: play $(var bag) --rate $(var rate) --delay 3
    on_exit: shutdown
