# A recorded bag (real drivers or the simulator) through every node, streamed to a Rerun viewer.
#   launch launch_configs/replay.yaml bag:=BAG [rate:=1.0] [rerun:="--save out/replay.rrd"]
launch:
- arg: {name: bag}
- arg: {name: rate, default: "1.0"}
- arg: {name: out, default: out}
- arg: {name: rerun, default: "--connect"}
- include:
    file: nodes.yaml
    arg:
    - {name: out, value: $(var out)}
    - {name: rerun, value: $(var rerun)}
- executable:
    name: player
    cmd: bag play $(var bag) --rate $(var rate) --delay 3
    on_exit: shutdown
