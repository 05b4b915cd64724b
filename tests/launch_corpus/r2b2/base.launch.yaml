launch:

- arg:
    name: robot_model
    default: "$(dirname)/../config/urdf/r2b2.urdf"
- arg:
    name: map_file
    default: "$(dirname)/../config/map/b2-downstairs4.yaml"
- arg:
    name: nav_params_file
    default: "$(dirname)/../config/params/nav2_params.yaml"

- arg:
    name: test_mode
    default: 'False'


- node:
    pkg: roboclaw_driver2
    exec: roboclaw_node
    name: roboclaw
    param:
      - name: loop_hz
        value: 20
      - name: speed_cmd_topic
        value: roboclaw/speed_command
      - name: stats_topic
        value: roboclaw/stats
      - name: test_mode
        value: $(var test_mode)
      - name: dev_names
        value: "/dev/ttyACM0,/dev/ttyACM1"
    # args: "--ros-args --log-level roboclaw_driver:=debug"

- node:
    pkg: r2b2_base
    exec: base_node
    name: base_node
    param:
      - name: loop_hz
        value: 20
      - name: cmd_vel_topic
        value: cmd_vel
      - name: odom_topic
        value: odom
      - name: speed_command_topic
        value: roboclaw/speed_command
      - name: roboclaw_front_stats_topic
        value: roboclaw/stats
      - name: log_leve
        value: info
      - name: publish_odom_tf
        value: True
    # args: "--ros-args --log-level base_node:=debug"

# - node:
#     pkg: joint_state_publisher
#     exec: joint_state_publisher
#     name: joint_state_publisher
#     param:
#       - name: use_gui
#         value: False

- node:
    pkg: robot_state_publisher
    exec: robot_state_publisher
    name: robot_state_publisher
    param:
      - name: robot_description
        value: "$(command 'xacro $(dirname)/../config/urdf/r2b2.xacro')"

- node:
    pkg: sllidar_ros2
    exec: sllidar_node
    param:
      - name: serial_port
        value: "/dev/ttyUSB0"
      - name: serial_baudrate
        value: 115200
      - name: frame_id
        value: scanner_link
      - name: inverted
        value: false
      - name: angle_compensate
        value: false
    output: screen

# # Intel RealSense
# - include:
#     file: "$(find-pkg-share realsense2_camera)/launch/rs_launch.py"
#     # arg:
#     #   - name: test_mode
#     #     value: 'True'

# Nav2
- include:
    file: "$(find-pkg-share nav2_bringup)/launch/bringup_launch.py"
    arg:
      # - name: namespace
      #   value: ''
      # - name: use_namespace
      #   value: False
      # - name: slam
      #   value: False
      - name: map
        value: "$(var map_file)"
      - name: use_sim_time
        value: 'False'
      - name: params_file
        value: "$(var nav_params_file)"
      # - name: autostart
      #   value:
      - name: use_composition
        value: 'False'
      # - name: use_respawn
      #   value: True
