# A recorded bag (real drivers or the simulator) through every node, streamed to a Rerun viewer.
#   launch launch_configs/replay.launch.yaml bag:=BAG [rate:=1.0] [rerun:="--save out/replay.rrd"]
launch:
- arg: {name: bag}
- arg: {name: rate, default: "1.0"}
- arg: {name: out, default: out}
- arg: {name: rerun, default: "--connect"}
- include:
    file: $(find-pkg-share plantstereo)/launch/nodes.launch.yaml
    arg:
    - {name: out, value: $(var out)}
    - {name: rerun, value: $(var rerun)}
- node:
    pkg: plantstereo
    exec: bag
    name: player
    args: play $(var bag) --rate $(var rate) --delay 3
    on_exit: shutdown
