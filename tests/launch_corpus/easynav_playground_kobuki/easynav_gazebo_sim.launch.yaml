# Copyright 2026 Intelligent Robotics Lab
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

# Simulation + EasyNav + RViz2. The easynav_<config>.launch.yaml files include
# this one with their own params_file and rviz_config.

launch:
- arg:
    name: params_file
    default: $(find-pkg-share easynav_playground_kobuki)/params/costmap.rpp.params.yaml
    description: EasyNav ROS 2 parameters file
- arg:
    name: rviz_config
    default: $(find-pkg-share easynav_playground_kobuki)/rviz/easynav_costmap.rviz
    description: RViz2 configuration file
- arg: {name: gui, default: 'true', description: Set to false to run Gazebo headless}
- arg: {name: rviz, default: 'true', description: Start RViz2}
- arg: {name: lidar_range, default: '3.0', description: Maximum lidar range (m)}
- arg: {name: camera, default: 'false', description: Enable the RGBD camera}

- include:
    file: $(find-pkg-share easynav_playground_kobuki)/launch/gazebo_sim.launch.yaml
    arg:
    - {name: gui, value: $(var gui)}
    - {name: lidar_range, value: $(var lidar_range)}
    - {name: camera, value: $(var camera)}

# Give Gazebo time to come up before starting EasyNav
- timer:
    period: 5.0
    children:
    - node:
        pkg: easynav_system
        exec: system_main
        output: screen
        on_exit: shutdown
        param:
        - from: $(var params_file)

- node:
    if: $(var rviz)
    pkg: rviz2
    exec: rviz2
    output: screen
    args: -d $(var rviz_config)
    param:
    - {name: use_sim_time, value: true}
