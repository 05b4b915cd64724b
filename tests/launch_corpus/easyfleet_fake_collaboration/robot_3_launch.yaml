# Copyright 2026 Intelligent Robotics Lab
#
# This file is part of the project EasyFleet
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

# robot_3 in the "collaboration" scenario: one process (robot_node)
# hosting navigation + manipulation, namespaced under /robot_3 so its
# actions and /capabilities identity never collide with robot_1 or
# robot_2. Can be run standalone.
#
# Deliberately no `name:` on this node: with several distinctly-named
# capability nodes living in one process, there is no single node name to
# remap to -- each capability already carries its own explicit name (set
# by its own constructor).
launch:
  - set_env: {name: "RMW_IMPLEMENTATION", value: "rmw_zenoh_cpp"}
  - group:
      - push_ros_namespace:
          namespace: "robot_3"

      - node:
          pkg: "easyfleet_fake_collaboration_deployment"
          exec: "robot_node"
          output: "screen"
          param:
            - from: "$(find-pkg-share easyfleet_fake_collaboration_deployment)/config/robot_3/robot_params.yaml"
            - from: "$(find-pkg-share easyfleet_fake_collaboration_deployment)/config/robot_3/navigation_params.yaml"
            - from: "$(find-pkg-share easyfleet_fake_collaboration_deployment)/config/robot_3/manipulation_params.yaml"
