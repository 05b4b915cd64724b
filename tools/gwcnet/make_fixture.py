#!/usr/bin/env python3
"""Makes the stereo node's GwcNet test fixture: trains the tiny GwcNet-shaped stand-in on simulator
pairs, exports it with export_gwcnet (as a user's checkout would be) and writes onnxruntime's golden output.

Training pairs are full-resolution PlantStereo-rig renders (disparities ~200–260 px) with the right crop
taken D_min columns further left, so a maxdisp-64 network learns exactly what the node's disparity offset
feeds it. Writes into --out: tiny-gwcnet-gc.onnx/.json, golden_left.png, golden_right.png, golden.tiff,
golden.json, and two small malformed models for the load-time checks (one_input.onnx: one input;
fixed_150x260.onnx: fixed input sizes that are no multiple of 16).
"""
import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import onnxruntime
import tifffile
import torch
import torch.nn.functional as F
from PIL import Image

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import export_gwcnet  # noqa: E402

MAXDISP = 64
CROP = (64, 128)
GOLDEN = (150, 260)  # not multiples of 16: the golden output covers padding and cropping


def render(sim, work, seed, frames):
    scene = work / f"scene-{seed}.yaml"
    scene.write_text(f"seed: {seed}\n")
    out = work / f"seed-{seed}"
    subprocess.run([str(sim), "--scene", str(scene), "dataset", "--out", str(out), "--frames", str(frames),
                    "--split", "1,0,0"], check=True, stdout=subprocess.DEVNULL)
    pairs = []
    for left in sorted(out.glob("*/training/left_view/*.png")):
        split = left.parent.parent
        right = split / "right_view" / left.name
        disparity = split / "disp_high_acc" / (left.stem + ".tiff")
        pairs.append((np.asarray(Image.open(left).convert("RGB")), np.asarray(Image.open(right).convert("RGB")),
                      tifffile.imread(disparity).astype(np.float32)))
    return pairs


def offset_crop(pair, rng, size, margin):
    """A crop of the left view and the right view shifted by the crop's offset D_min; disparity − D_min."""
    left, right, disparity = pair
    h, w = size
    for _ in range(100):
        y0 = int(rng.integers(0, left.shape[0] - h + 1))
        x0 = int(rng.integers(280, left.shape[1] - w + 1))
        truth = disparity[y0:y0 + h, x0:x0 + w]
        valid = truth[truth > 0]
        if valid.size < h * w // 4:
            continue
        offset = max(0, int(np.floor(np.percentile(valid, 1))) - int(rng.integers(0, margin + 1)))
        return (left[y0:y0 + h, x0:x0 + w], right[y0:y0 + h, x0 - offset:x0 - offset + w],
                np.where(truth > 0, truth - offset, 0.0).astype(np.float32), offset, (y0, x0))
    raise RuntimeError("no crop with enough ground truth")


def batch(pairs, rng, count):
    crops = [offset_crop(pairs[int(rng.integers(len(pairs)))], rng, CROP, 12) for _ in range(count)]
    left = torch.cat([export_gwcnet.normalise(c[0]) for c in crops])
    right = torch.cat([export_gwcnet.normalise(c[1]) for c in crops])
    return left, right, torch.from_numpy(np.stack([c[2] for c in crops]))


def train(net, pairs, minutes, seed):
    rng = np.random.default_rng(seed)
    optimiser = torch.optim.Adam(net.parameters(), lr=1e-3)
    net.train()
    started, step = time.time(), 0
    while time.time() - started < minutes * 60:
        left, right, truth = batch(pairs, rng, 4)
        mask = (truth > 0) & (truth < MAXDISP - 1)
        outputs = net(left, right)
        weights = np.linspace(0.5, 1.0, len(outputs))
        loss = sum(wt * F.smooth_l1_loss(out[mask], truth[mask]) for wt, out in zip(weights, outputs))
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        step += 1
        if step % 50 == 0:
            print(f"make_fixture: step {step}, loss {loss.item():.3f}", flush=True)
    net.eval()
    return step


def run_onnx(session, left, right):
    """The sidecar's pre-processing (normalise, zero pad top/right to 16), onnxruntime, crop back."""
    h, w = left.shape[:2]
    l, top = export_gwcnet.pad_top_right(export_gwcnet.normalise(left))
    r, _ = export_gwcnet.pad_top_right(export_gwcnet.normalise(right))
    out = session.run(["disparity"], {"left": l.numpy(), "right": r.numpy()})[0]
    return out[0, top:top + h, :w]


def malformed_models(out):
    """Graphs that a sidecar must refuse: one input only; fixed input sizes that are not multiples of 16."""
    import onnx
    from onnx import TensorProto, helper

    def save(name, inputs, node):
        graph = helper.make_graph([node], name, inputs,
                                  [helper.make_tensor_value_info("disparity", TensorProto.FLOAT, ["batch", "height", "width"])])
        model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
        onnx.checker.check_model(model)
        onnx.save(model, str(out / f"{name}.onnx"))
        (out / f"{name}.json").write_text((out / "tiny-gwcnet-gc.json").read_text())

    dynamic = ["batch", 3, "height", "width"]
    save("one_input", [helper.make_tensor_value_info("left", TensorProto.FLOAT, dynamic)],
         helper.make_node("ReduceMean", ["left"], ["disparity"], axes=[1], keepdims=0))
    fixed = [1, 3, 150, 260]
    save("fixed_150x260", [helper.make_tensor_value_info("left", TensorProto.FLOAT, fixed),
                           helper.make_tensor_value_info("right", TensorProto.FLOAT, fixed)],
         helper.make_node("Sub", ["left", "right"], ["disparity"]))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim", default=str(HERE.parents[1] / "target/release/sim"))
    parser.add_argument("--out", default=str(HERE.parents[1] / "nodes/stereo/tests/fixtures/gwcnet"))
    parser.add_argument("--minutes", type=float, default=4.0)
    parser.add_argument("--seeds", type=int, default=3, help="training scenes (4 plants each)")
    parser.add_argument("--frames", type=int, default=3, help="frames per plant and scene")
    args = parser.parse_args()
    torch.manual_seed(0)
    torch.set_num_threads(2)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        pairs = [p for seed in range(1, args.seeds + 1) for p in render(args.sim, work, seed, args.frames)]
        held_out = render(args.sim, work, 1000, 1)
        print(f"make_fixture: {len(pairs)} training pairs, {len(held_out)} held out")
        standin = HERE / "standin"
        models = export_gwcnet.import_models(standin)
        net = models.__models__["tiny-gwcnet-gc"](MAXDISP)
        steps = train(net, pairs, args.minutes, seed=0)
        checkpoint = work / "tiny.ckpt"
        torch.save({"model": {f"module.{k}": v for k, v in net.state_dict().items()}}, checkpoint)
        model = out / "tiny-gwcnet-gc.onnx"
        export_gwcnet.main(["--checkout", str(standin), "--checkpoint", str(checkpoint), "--model",
                            "tiny-gwcnet-gc", "--maxdisp", str(MAXDISP), "--trace-size", "128x256",
                            "--out", str(model)])
    session = onnxruntime.InferenceSession(str(model), providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(1000)
    errors = []
    for pair in held_out:
        left, right, truth, _, _ = offset_crop(pair, rng, (160, 480), 0)
        pred = run_onnx(session, left, right)
        valid = (truth > 0) & (truth < MAXDISP)
        errors.append(float(np.abs(pred - truth)[valid].mean()))
    left, right, truth, offset, origin = offset_crop(held_out[0], np.random.default_rng(7), GOLDEN, 4)
    golden = run_onnx(session, left, right)
    Image.fromarray(left).save(out / "golden_left.png")
    Image.fromarray(right).save(out / "golden_right.png")
    tifffile.imwrite(out / "golden.tiff", golden.astype(np.float32))
    (out / "golden.json").write_text(json.dumps({
        "source": "simulator seed 1000, spinach, frame 0", "crop_origin_yx": origin, "offset": offset,
        "note": "right view already shifted by offset: golden.tiff is the network output for this pair",
        "training_steps": steps, "held_out_epe_px": errors,
    }, indent=2) + "\n")
    malformed_models(out)
    print(f"make_fixture: {steps} steps; held-out EPE {np.round(errors, 3).tolist()} px; wrote {out}")


if __name__ == "__main__":
    main()
