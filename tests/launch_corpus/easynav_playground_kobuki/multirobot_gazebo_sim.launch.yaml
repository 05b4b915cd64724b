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

# Gazebo with the small house world and two Kobukis, r1 and r2.
# Spawn poses match the initial poses in params/costmap_multirobot.params.yaml.

launch:
- arg:
    name: world
    default: $(find-pkg-share easynav_playground_kobuki)/worlds/small_house.world
    description: Gazebo world file
- arg: {name: gui, default: 'true', description: Set to false to run Gazebo headless}
- arg: {name: lidar_range, default: '3.0', description: Maximum lidar range (m)}

- include:
    file: $(find-pkg-share easynav_playground_kobuki)/launch/world.launch.yaml
    arg:
    - {name: world, value: $(var world)}
    - {name: gui, value: $(var gui)}

- include:
    file: $(find-pkg-share easynav_playground_kobuki)/launch/kobuki.launch.yaml
    arg:
    - {name: name, value: kobuki_1}
    - {name: namespace, value: r1}
    - {name: lidar_range, value: $(var lidar_range)}

- include:
    file: $(find-pkg-share easynav_playground_kobuki)/launch/kobuki.launch.yaml
    arg:
    - {name: name, value: kobuki_2}
    - {name: namespace, value: r2}
    - {name: x, value: '2.0'}
    - {name: y, value: '1.0'}
    - {name: lidar_range, value: $(var lidar_range)}
