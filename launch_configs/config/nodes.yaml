# Parameters of the plantstereo nodes (rcl params-file format). The paper's matcher settings are the
# nodes' defaults; these are the choices for a close-range plant rig.
stereo:
  ros__parameters:
    method: sgm
    # The registered disparity (or the last frame) sets the search window: ~100 disparities, not 256.
    window: auto
    auto_margin: 8.0
    # GwcNet instead (docs/gwcnet.md): the window's minimum becomes the disparity offset.
    # method: gwcnet
    # model: /path/to/gwcnet-gc-192.onnx   # sidecar gwcnet-gc-192.json beside it
    # runtime: ort                         # tract (CPU, default) or ort (ORT_DYLIB_PATH)
    # device: cuda                         # cpu | cuda | tensorrt (ort only)
cloud:
  ros__parameters:
    min_depth: 0.3
    max_depth: 1.0
    ply_every: 10
eval:
  ros__parameters:
    warn_bad3: 10.0
    summary_every: 10
