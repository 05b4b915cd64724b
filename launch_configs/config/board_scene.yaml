# The paper's registration test (Sec. IV-C): a chessboard of 8×11 inner corners (15 mm squares) held
# 0.6 m in front of the depth camera, over the plant; the depth camera also gives its 2D image
# (mech_color.png), in which `register report --board 8x11` finds the corners.
seed: 3
zed: {supersampling: 3}
mech: {color_image: true}
scene: {board: {inner_corners: [8, 11], square_mm: 15, distance_m: 0.6, tilt_deg: [8, -12]}}
frames: {count: 1}
