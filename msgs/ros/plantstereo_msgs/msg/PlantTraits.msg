# One frame's plant traits, from the cloud node (/plantstereo/traits).
# Lengths in metres, areas in m², in the header's frame (the ZED-left optical frame).
# The ground plane is ground_normal · p + ground_offset = 0, its normal towards the camera.

# Stamp and frame of the stereo disparity the cloud was made from.
std_msgs/Header header
# Height of the plant's top above the ground plane (m).
float64 plant_height
# Ground area the plant covers seen from above: occupied grid cells (m²).
float64 canopy_area
# Area of the convex hull of the plant's projection on the ground (m²).
float64 footprint_area
# Cloud points labelled plant and ground.
uint32 plant_points
uint32 ground_points
geometry_msgs/Vector3 ground_normal
float64 ground_offset
# False when no ground plane was found (the plane and the height are then zero).
bool ground_found
