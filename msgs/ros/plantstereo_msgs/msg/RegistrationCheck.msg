# One depth frame's registration error, as the register node measures it against the ZED (stereo's
# confident disparity and the views' photometric consistency), and what online refinement did with it
# (/plantstereo/registered/check). Stamped as the depth image, in the ZED-left optical frame.

std_msgs/Header header
# False when the frame gave no estimate (status says why); error_px is then NaN.
bool measured
# Mean ZED-left image motion of the depth points from the transform in use to the one that fits the
# ZED's data (px).
float64 error_px
# Depth points tried, those that fit, and the fit's median residual (ln grey level).
uint32 points
uint32 inliers
float64 median_residual
# Whether online refinement is on, and what this frame did: "moved 0.82 px", "gathering 2 of 3",
# "held: …", or why no estimate was made.
bool refining
string status
# The depth camera → ZED-left transform that registers the next depth images.
geometry_msgs/Transform transform
# Seconds the check took.
float64 seconds
