#!/usr/bin/env python3
"""Exports a GwcNet checkout + checkpoint to opset-17 ONNX with dynamic height/width and a JSON sidecar
for the stereo node's `method: gwcnet`.

The checkout's two cost-volume builders fill zero volumes in place, which exports as dozens of ScatterND
nodes; here they are swapped, at export time only, for shift-and-stack forms that compute the same
volume, and the size-based trilinear upsampling for its fixed 4× scale factor. No model code is copied:
the user's own classes are imported from --checkout.

    export_gwcnet.py --checkout ~/GwcNet --checkpoint ckpt/checkpoint_000299.ckpt \
        --model gwcnet-gc --maxdisp 192 --out gwcnet-gc.onnx
"""
import argparse
import importlib
import json
import sys
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

MEAN = [0.485, 0.456, 0.406]
STD = [0.229, 0.224, 0.225]
SCALE = 1.0 / 255.0
PAD_MULTIPLE = 16
FORMAT = "plantstereo-gwcnet"


def shifted_gwc_volume(left, right, maxdisp, groups):
    """Group-wise correlation of left with right shifted by each disparity; zero where x < d."""
    b, c, h, w = left.shape
    slices = []
    for d in range(maxdisp):
        shifted = right if d == 0 else F.pad(right[:, :, :, :-d], (d, 0))
        slices.append((left * shifted).reshape(b, groups, c // groups, h, w).mean(dim=2))
    return torch.stack(slices, dim=2)


def shifted_concat_volume(left, right, maxdisp):
    """Left features beside right features shifted by each disparity; both zero where x < d."""
    slices = []
    for d in range(maxdisp):
        if d == 0:
            slices.append(torch.cat((left, right), 1))
        else:
            masked_left = F.pad(left[:, :, :, d:], (d, 0))
            shifted = F.pad(right[:, :, :, :-d], (d, 0))
            slices.append(torch.cat((masked_left, shifted), 1))
    return torch.stack(slices, dim=2)


class ScaleFactorFunctional:
    """torch.nn.functional, except that a trilinear resize to an explicit size becomes a resize by the
    (integer) scale factor that size implies: one Resize node instead of shape arithmetic and `If`."""

    def __getattr__(self, name):
        return getattr(F, name)

    def _resize(self, x, size=None, scale_factor=None, mode="nearest", align_corners=None, **kw):
        if size is not None and mode == "trilinear":
            factors = tuple(float(int(s) // int(i)) for s, i in zip(size, x.shape[2:]))
            return F.interpolate(x, scale_factor=factors, mode="trilinear", align_corners=bool(align_corners))
        return F.interpolate(x, size=size, scale_factor=scale_factor, mode=mode, align_corners=align_corners, **kw)

    def interpolate(self, *args, **kwargs):
        return self._resize(*args, **kwargs)

    def upsample(self, *args, **kwargs):
        return self._resize(*args, **kwargs)


def import_models(checkout):
    """The checkout's `models` package (reference layout: models.__models__, models.gwcnet)."""
    checkout = Path(checkout).resolve()
    if not (checkout / "models" / "__init__.py").is_file():
        sys.exit(f"export_gwcnet: {checkout} is not a GwcNet checkout: models/__init__.py is missing")
    sys.path.insert(0, str(checkout))
    models = importlib.import_module("models")
    if not hasattr(models, "__models__"):
        sys.exit(f"export_gwcnet: {checkout}/models has no __models__ table")
    return models


def patch_for_export(models):
    """Swaps the volume builders and the upsampling in every module of the checkout that uses them."""
    patched = []
    for name, module in list(sys.modules.items()):
        if not name.startswith("models") or module is None:
            continue
        if hasattr(module, "build_gwc_volume"):
            module.build_gwc_volume = shifted_gwc_volume
            patched.append(f"{name}.build_gwc_volume")
        if hasattr(module, "build_concat_volume"):
            module.build_concat_volume = shifted_concat_volume
            patched.append(f"{name}.build_concat_volume")
        if getattr(module, "F", None) is F:
            module.F = ScaleFactorFunctional()
            patched.append(f"{name}.F")
    if not any(p.endswith("build_gwc_volume") for p in patched):
        sys.exit("export_gwcnet: no build_gwc_volume found in the checkout's models package")
    return patched


def load_checkpoint(model, path):
    state = torch.load(path, map_location="cpu", weights_only=False)
    state = state.get("model", state) if isinstance(state, dict) else state
    state = {k.removeprefix("module."): v for k, v in state.items()}
    missing, unexpected = model.load_state_dict(state, strict=False)
    if missing or unexpected:
        sys.exit(f"export_gwcnet: checkpoint {path} does not fit the model: missing {missing[:5]}, "
                 f"unexpected {unexpected[:5]}")


def calibrate_batchnorm(model, pairs):
    """Recomputes BatchNorm statistics from `pairs` (random weights otherwise give logits near 1e14)."""
    norms = [m for m in model.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    for m in norms:
        m.reset_running_stats()
        m.momentum = None
    model.train()
    with torch.no_grad():
        for left, right in pairs:
            model(left, right)
    model.eval()


def calibration_pairs(directory, size, count=4):
    """Up to `count` top-left crops of `size` from the pairs in directory/{left,right}_view."""
    from PIL import Image

    lefts = sorted((directory / "left_view").glob("*.png"))[:count]
    if not lefts:
        sys.exit(f"export_gwcnet: no left_view/*.png under {directory}")
    h, w = size
    crop = lambda p: np.asarray(Image.open(p).convert("RGB"))[:h, :w]
    return [(normalise(crop(p)), normalise(crop(directory / "right_view" / p.name))) for p in lefts]


def normalise(rgb):
    """HxWx3 uint8 → 1x3xHxW float, as the sidecar says (RGB/255, ImageNet mean/std)."""
    x = torch.from_numpy(np.ascontiguousarray(rgb)).float().permute(2, 0, 1) * torch.tensor(SCALE)
    x = (x - torch.tensor(MEAN).view(3, 1, 1)) / torch.tensor(STD).view(3, 1, 1)
    return x.unsqueeze(0)


def pad_top_right(x, multiple=PAD_MULTIPLE):
    h, w = x.shape[-2:]
    top, right = (-h) % multiple, (-w) % multiple
    return F.pad(x, (0, right, top, 0)), top


class LastPrediction(torch.nn.Module):
    """The network's final disparity, 1xHxW."""

    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, left, right):
        out = self.net(left, right)
        return out[-1] if isinstance(out, (list, tuple)) else out


def export(net, model_name, maxdisp, out, trace_hw):
    """Writes OUT (.onnx) and OUT with .json; returns the sidecar."""
    import onnx

    h, w = trace_hw
    if w <= maxdisp or h % PAD_MULTIPLE or w % PAD_MULTIPLE:
        sys.exit(f"export_gwcnet: trace size {h}x{w} must be multiples of {PAD_MULTIPLE} with width > maxdisp")
    wrapper = LastPrediction(net).eval()
    generator = torch.Generator().manual_seed(0)
    left = torch.randn(1, 3, h, w, generator=generator)
    right = torch.randn(1, 3, h, w, generator=generator)
    out = Path(out)
    torch.onnx.export(
        wrapper, (left, right), str(out), opset_version=17, dynamo=False,
        input_names=["left", "right"], output_names=["disparity"],
        dynamic_axes={"left": {2: "height", 3: "width"}, "right": {2: "height", 3: "width"},
                      "disparity": {1: "height", 2: "width"}},
    )
    proto = onnx.load(str(out))
    for key, value in {"plantstereo.maxdisp": str(maxdisp), "plantstereo.pad_multiple": str(PAD_MULTIPLE),
                       "plantstereo.model": model_name}.items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.checker.check_model(proto)
    onnx.save(proto, str(out))
    sidecar = {
        "format": FORMAT, "version": 1, "model": model_name, "maxdisp": maxdisp,
        "inputs": ["left", "right"], "output": "disparity", "layout": "NCHW", "channels": "rgb",
        "scale": SCALE, "mean": MEAN, "std": STD,
        "pad_multiple": PAD_MULTIPLE, "pad": "top_right", "pad_value": 0.0, "opset": 17,
    }
    out.with_suffix(".json").write_text(json.dumps(sidecar, indent=2) + "\n")
    return sidecar


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkout", required=True, help="GwcNet checkout (has models/__init__.py)")
    parser.add_argument("--checkpoint", help="trained weights (.ckpt with a 'model' state dict)")
    parser.add_argument("--random-weights", action="store_true", help="no checkpoint: initial weights")
    parser.add_argument("--calibrate", help="directory with left_view/ and right_view/ PNGs: recompute "
                        "BatchNorm statistics on crops of them (for --random-weights benchmarks)")
    parser.add_argument("--model", default="gwcnet-gc", help="key of models.__models__")
    parser.add_argument("--maxdisp", type=int, default=192)
    parser.add_argument("--trace-size", default="256x512", help="HxW used for tracing")
    parser.add_argument("--out", required=True, help="ONNX file; the sidecar is written beside it (.json)")
    args = parser.parse_args(argv)
    if bool(args.checkpoint) == args.random_weights:
        sys.exit("export_gwcnet: give --checkpoint or --random-weights")
    if args.maxdisp % 4:
        sys.exit(f"export_gwcnet: maxdisp {args.maxdisp} is not a multiple of 4")
    models = import_models(args.checkout)
    if args.model not in models.__models__:
        sys.exit(f"export_gwcnet: model '{args.model}' is not one of {sorted(models.__models__)}")
    net = models.__models__[args.model](args.maxdisp)
    if args.checkpoint:
        load_checkpoint(net, args.checkpoint)
    h, w = (int(v) for v in args.trace_size.lower().split("x"))
    if args.calibrate:
        calibrate_batchnorm(net, calibration_pairs(Path(args.calibrate), (h, w)))
    net.eval()
    probe = (torch.randn(1, 3, h, w), torch.randn(1, 3, h, w))
    with torch.no_grad():
        reference = LastPrediction(net)(*probe)
    patched = patch_for_export(models)
    with torch.no_grad():
        swapped = LastPrediction(net)(*probe)
    print(f"export_gwcnet: patched {', '.join(patched)}; max |Δ| vs the checkout's own forward "
          f"{(swapped - reference).abs().max().item():.2e} px")
    export(net, args.model, args.maxdisp, args.out, (h, w))
    print(f"export_gwcnet: wrote {args.out} and {Path(args.out).with_suffix('.json')}")


if __name__ == "__main__":
    main()
