# A scene file for `sim --scene FILE ...`: every field is optional; these are the defaults, the
# PlantStereo rig (ZED 2i calibrated at HD2K, published as zed-ros2-wrapper does; Mech-Mind Pro S with its
# calibrated transform).
seed: 0
zed:
  publish: hd2k_half       # the driver's whole rectified frame: hd2k_native 2208×1242 (grab HD2K,
                           # pub_resolution NATIVE), hd2k_half 1104×621 (HD2K, CUSTOM ÷ 2), hd1080_half
                           # 960×540 (a stock ZED 2i), or paper_crop (the paper's offline crop of HD2K)
  width: null              # paper_crop only: the crop's size (null: the paper's 1046×606)
  height: null
  f: 1384.4                # rectified focal length at HD2K, px; scaled with the published size
  cx_full: 1093.5342       # principal point of the full 2208×1242 image
  cy_full: 606.4279
  baseline: 0.1216         # m; the right camera_info carries Tx = −f·B
  crop: null               # paper_crop only: [x, y] of the crop's top-left corner; null centres it on the Mech-Mind's view
  supersampling: 2         # 2×2 samples per pixel (anti-aliasing)
mech:
  width: 1920
  height: 1200
  k: [2734.9911, 0, 964.9017, 0, 2734.7569, 622.0475, 0, 0, 1]
  r: [0.99022184, 0.01741097, -0.13840878, -0.02072163, 0.99953165, -0.0225139, 0.13795202, 0.02516189, 0.990118958]
  t_mm: [36.82, -54.59, -23.53]        # P_zed = R·P_mech + t
  projector_offset_mm: [-120, 0, 0]    # unlit pixels (projector shadows) have no depth
  noise_mm_at_0_6m: 0.05
  min_range_m: 0.5
  max_range_m: 1.0
  invalid: zero                        # or nan
  color_image: false                   # also the 2D image, in the depth pixels (/mechmind/color_image)
scene:
  plant: spinach           # spinach | tomato | pepper | pumpkin
  ground_distance_m: 0.82  # ZED-left to the soil at the plant's base
  ground_tilt_deg: 25
  plant_height_m: 0.17
  pebbles: true
  pot: false
  board: null              # a chessboard in front: {inner_corners: [8, 11], square_mm: 15, distance_m: 0.6, tilt_deg: [8, -12]}
imaging:
  ambient: 0.35
  light_direction: [0.3, -0.8, -0.5]
  noise_sigma: 1.5         # grey levels
  right_gain: 0.985
frames:
  count: 10
  rotation_deg_per_frame: 3   # the plant turns on its base between frames
  rate_hz: 15
  mech_delay_ms: 4            # Mech-Mind stamps lag the ZED's
  mech_every: 5               # the Mech-Mind captures every 5th ZED frame (3 Hz)
drivers:                      # topic and frame names of these driver releases (legacy: zed4, mecheye2.0)
  zed: zed5                   # zed-ros2-wrapper 5.1+: /zed/zed_node/left/color/rect/image, bgra8
  depth: mecheye2.3           # Mech-Eye ROS 2 interface, SDK 2.3.4+: /mechmind/depth_map
