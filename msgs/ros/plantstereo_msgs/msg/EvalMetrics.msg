# One frame's stereo disparity scored against the registered (depth-camera) disparity with the
# PlantStereo metrics, over the pixels with 0 < d* < D_max (/plantstereo/eval/metrics).
# "counted" takes an invalid estimate as 0; "valid_only" leaves invalid estimates out.

# Stamp and frame of the stereo disparity scored.
std_msgs/Header header
# The bad-δ thresholds (px), and the share (%) of pixels whose error is above each.
float64[] thresholds
float64[] bad_counted
float64[] bad_valid_only
# End-point error and root-mean-square error (px).
float64 epe_counted
float64 rmse_counted
float64 epe_valid_only
float64 rmse_valid_only
# Share (%) of the evaluated pixels with a valid estimate.
float64 density
# Pixels with a registered disparity (the ground truth) that were evaluated.
uint32 gt_pixels
# Frames scored so far by the publishing node.
uint32 frames
