# The ament prefix tests/launch_corpus.rs lays out for the corpus: every package the files name, each
# executable a stub (`lib/<pkg>/<exec>`, a shell script that prints its arguments), each corpus file at
# its path in its package's share, and the share files the launch files read or pass (empty, or the
# text given). Packages of Python launch files that are not in the corpus (nav2_bringup, slam_toolbox)
# are registered without the file, so including them fails as it would without the package.
packages:
  demo_nodes_cpp: {exec: [talker, listener]}
  dummy_map_server: {exec: [dummy_map_server]}
  dummy_sensors: {exec: [dummy_joint_states, dummy_laser]}
  robot_state_publisher: {exec: [robot_state_publisher]}
  dummy_robot_bringup:
    launch: {launch/dummy_robot_bringup_launch.yaml: ros2_demos/dummy_robot_bringup_launch.yaml}
    files: {launch/single_rrbot.urdf: "<robot name=\"single_rrbot\"><link name=\"world\"/></robot>\n"}
  demo_nodes_cpp_launch:
    launch: {launch/talker_listener_launch.yaml: ros2_demos/talker_listener_launch.yaml}
  launch_yaml_tests:
    launch: {launch/executable.yaml: ros2_launch/executable.yaml}
  tracetools_launch:
    launch: {launch/example_dual_session.launch.yaml: ros2_tracing/example_dual_session.launch.yaml}
  test_tracetools: {exec: [test_ping, test_pong]}
  semantic_inference_ros:
    exec: [backprojection_node, open_set_node]
    launch:
      launch/closed_set.launch.yaml: semantic_inference/closed_set.launch.yaml
      launch/open_set.launch.yaml: semantic_inference/open_set.launch.yaml
    files:
      config/models/ade20k-efficientvit_seg_l2.yaml: ""
      config/label_groupings/ade20k_mp3d.yaml: ""
      config/label_groupings/ade20k_indoor.yaml: ""
      config/distinct_150_colors.csv: ""
      config/openset_segmentation.yaml: ""
  rclcpp_components: {exec: [component_container, component_container_mt]}
  hydra:
    files:
      config/datasets/uhumans2.yaml: ""
      config/label_spaces/uhumans2_office_label_space.yaml: ""
      config/label_spaces/tesse_cd_office_label_space.yaml: ""
      config/label_spaces/ade20k_indoor_label_space.yaml: ""
      config/label_remaps/uhumans2_office.yaml: ""
      config/label_remaps/tesse_cd_office.yaml: ""
      config/lcd/default.yaml: ""
      config/lcd/uhumans2.yaml: ""
      config/extrinsics/uhumans2.yaml: ""
  hydra_ros:
    exec: [hydra_ros_node]
    launch:
      launch/hydra.launch.yaml: hydra_ros/hydra.launch.yaml
      launch/datasets/uhumans2.launch.yaml: hydra_ros/uhumans2.launch.yaml
    files:
      config/datasets/uhumans2.yaml: ""
      config/sinks/mesh_segmenter_sinks.yaml: ""
      config/sinks/gvd_places_sinks.yaml: ""
      config/sinks/active_window_sinks.yaml: ""
      config/hydra_ros_visualizer_plugins.yaml: ""
  hydra_visualizer:
    exec: [hydra_visualizer_node]
    launch: {launch/streaming_visualizer.launch.yaml: hydra_ros/streaming_visualizer.launch.yaml}
    files:
      config/visualizer_config.yaml: ""
      config/visualizer_plugins.yaml: ""
      config/external_plugins.yaml: ""
      rviz/streaming_visualizer.rviz: ""
  khronos_ros:
    exec: [khronos_node, odom_to_tf.py]
    launch:
      launch/khronos.launch.yaml: khronos/khronos.launch.yaml
      launch/uhumans2_khronos.launch.yaml: khronos/uhumans2_khronos.launch.yaml
      launch/jackal_khronos.launch.yaml: khronos/jackal_khronos.launch.yaml
      launch/datasets/play_uhumans.launch.yaml: khronos/play_uhumans.launch.yaml
      launch/datasets/play_jackal.launch.yaml: khronos/play_jackal.launch.yaml
      launch/datasets/tf/jackal_static_tf.launch.yaml: khronos/jackal_static_tf.launch.yaml
    files:
      config/datasets/uHumans2.yaml: ""
      config/datasets/uHumans2_openset.yaml: ""
      config/datasets/jackal.yaml: ""
      config/mapper/uHumans2.yaml: ""
      config/mapper/uHumans2_openset.yaml: ""
      config/mapper/jackal.yaml: ""
      config/rviz/uHumans2.rviz: ""
      config/rviz/jackal.rviz: ""
      config/openset/sam_clip.yaml: ""
      config/visualization/visualizer_config.yaml: ""
      config/visualization/visualizer_plugins.yaml: ""
  ianvs: {exec: [play_rosbag]}
  image_transport: {exec: [republish]}
  pose_graph_tools_ros: {}
  tf2_ros: {exec: [static_transform_publisher]}
  rviz2: {exec: [rviz2]}
  tutorial_pkg:
    launch:
      launch/navigation.launch.yaml: husarion_tutorial_pkg/navigation.launch.yaml
      launch/slam.launch.yaml: husarion_tutorial_pkg/slam.launch.yaml
      launch/amcl.launch.yaml: husarion_tutorial_pkg/amcl.launch.yaml
      launch/laser_filter.launch.yaml: husarion_tutorial_pkg/laser_filter.launch.yaml
      launch/explore.launch.yaml: husarion_tutorial_pkg/explore.launch.yaml
      launch/rviz.launch.yaml: husarion_tutorial_pkg/rviz.launch.yaml
    files:
      config/navigation.yaml: ""
      config/slam.yaml: ""
      config/amcl.yaml: ""
      config/laser_filter.yaml: ""
      config/explore.yaml: ""
      maps/map.yaml: ""
      rviz/navigation.rviz: ""
  nav2_bringup: {}
  slam_toolbox: {}
  laser_filters: {exec: [scan_to_scan_filter_chain]}
  nav2_amcl: {exec: [amcl]}
  nav2_map_server: {exec: [map_server]}
  nav2_lifecycle_manager: {exec: [lifecycle_manager]}
  explore_lite: {exec: [explore]}
  rosboard:
    exec: [rosboard_node]
    launch: {launch/launch.yaml: rosboard/launch.yaml}
  stella_tf_monitor:
    exec: [stella_tf_monitor_node]
    launch: {launch/example.launch.yaml: stella_tf_monitor/example.launch.yaml}
  apriltag_ros:
    launch: {launch/camera_36h11.launch.yml: apriltag_ros/camera_36h11.launch.yml}
    files: {cfg/tags_36h11.yaml: ""}
  habitat_ros:
    exec: [habitat_node.py, teleop.py]
    launch:
      launch/habitat.launch.yaml: habitat_ros/habitat.launch.yaml
      launch/teleop.launch.yaml: habitat_ros/teleop.launch.yaml
      launch/habitat_rviz.launch.yaml: habitat_ros/habitat_rviz.launch.yaml
    files: {config/habitat.yaml: "", config/habitat.rviz: ""}
  r2b2:
    launch: {launch/base.launch.yaml: r2b2/base.launch.yaml}
  r2b2_base: {exec: [base_node]}
  roboclaw_driver2: {exec: [roboclaw_node]}
  sllidar_ros2: {exec: [sllidar_node]}
  easynav_playground_kobuki:
    launch:
      launch/world.launch.yaml: easynav_playground_kobuki/world.launch.yaml
      launch/kobuki.launch.yaml: easynav_playground_kobuki/kobuki.launch.yaml
      launch/gazebo_sim.launch.yaml: easynav_playground_kobuki/gazebo_sim.launch.yaml
      launch/easynav_gazebo_sim.launch.yaml: easynav_playground_kobuki/easynav_gazebo_sim.launch.yaml
      launch/multirobot_gazebo_sim.launch.yaml: easynav_playground_kobuki/multirobot_gazebo_sim.launch.yaml
      launch/easynav_multirobot.launch.yaml: easynav_playground_kobuki/easynav_multirobot.launch.yaml
    files:
      worlds/small_house.world: ""
      models/README: ""
      config/bridge/clock_bridge.yaml: ""
      config/bridge/kobuki_bridge.yaml: ""
      config/bridge/kobuki_camera_bridge.yaml: ""
      urdf/kobuki.urdf.xacro: ""
      params/costmap.rpp.params.yaml: ""
      params/costmap_multirobot.params.yaml: ""
      rviz/easynav_costmap.rviz: ""
      rviz/easynav_multirobot.rviz: ""
  easynav_system: {exec: [system_main]}
  ros_gz_bridge: {exec: [parameter_bridge]}
  ros_gz_sim: {exec: [create]}
  gz_sim_vendor: {}
  easyfleet_fake_collaboration_deployment:
    exec: [robot_node, collaboration_mission_node]
    launch:
      launch/collaboration_launch.yaml: easyfleet_fake_collaboration/collaboration_launch.yaml
      launch/robot_1_launch.yaml: easyfleet_fake_collaboration/robot_1_launch.yaml
      launch/robot_2_launch.yaml: easyfleet_fake_collaboration/robot_2_launch.yaml
      launch/robot_3_launch.yaml: easyfleet_fake_collaboration/robot_3_launch.yaml
    files:
      config/robot_1/robot_params.yaml: ""
      config/robot_1/navigation_params.yaml: ""
      config/robot_1/perception_params.yaml: ""
      config/robot_2/robot_params.yaml: ""
      config/robot_2/navigation_params.yaml: ""
      config/robot_2/perception_params.yaml: ""
      config/robot_3/robot_params.yaml: ""
      config/robot_3/navigation_params.yaml: ""
      config/robot_3/manipulation_params.yaml: ""
# Commands on PATH for $(command ...) (stubs in the test's bin/): xacro prints a fixed robot.
commands:
  xacro: "#!/bin/sh\necho '<robot name=\"kobuki\"/>'\n"
