#!/usr/bin/env python3
"""Convert AMO's TorchScript policy (`amo_jit.pt`) to the ONNX file wbhold loads.

AMO (OpenTeleVision/AMO, Apache-2.0) ships its main network only as TorchScript. wbhold runs
policies with tract-onnx, so convert your copy once:

    pip install torch onnx            # CPU builds are enough; onnxruntime is optional (check)
    python policies/amo/convert_amo_jit.py path/to/amo_jit.pt "$WBHOLD_POLICIES/amo/amo_policy.onnx"

Then `policies/amo.toml` finds it (its `[network] file = "amo/amo_policy.onnx"`). The manifest
pins no sha256 for this file because its bytes depend on the torch version; the script checks
the *input* instead: the upstream `amo_jit.pt` is git blob
241f159ae433b3178a3b0efb4789adbfa699f9b5 (OpenTeleVision/AMO @ 6a2be3fc, ~17.8 MB).

The exported graph has the signature policies/amo.toml expects:
inputs `obs` f32 [1, 1043] and `extra_hist` f32 [1, 2325], output `action` f32 [1, 15],
opset 17, fixed shapes, legacy TorchScript exporter (dynamo=False). The script refuses a result
in which `extra_hist` was pruned as unused, and, when onnxruntime is installed, compares the
ONNX output with TorchScript's on random inputs.

Not run in CI (torch is not a dependency of wbhold).
"""
import argparse
import hashlib
import sys
from pathlib import Path

UPSTREAM_BLOB = "241f159ae433b3178a3b0efb4789adbfa699f9b5"
OBS, EXTRA, ACTIONS = 1043, 2325, 15


def git_blob_sha1(data: bytes) -> str:
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("jit", type=Path, help="amo_jit.pt from the AMO repository")
    ap.add_argument("out", type=Path, help="output, e.g. $WBHOLD_POLICIES/amo/amo_policy.onnx")
    ap.add_argument("--force", action="store_true", help="convert even if amo_jit.pt is not the upstream blob")
    ap.add_argument("--device", default="cpu", help="torch device to load on (the upstream file was traced on cuda:0; use cuda if cpu fails)")
    args = ap.parse_args()

    data = args.jit.read_bytes()
    blob = git_blob_sha1(data)
    if blob != UPSTREAM_BLOB:
        msg = f"{args.jit}: git blob {blob}, upstream amo_jit.pt is {UPSTREAM_BLOB}"
        if not args.force:
            print(f"error: {msg} (a git-lfs pointer or a different checkpoint?); --force converts anyway", file=sys.stderr)
            return 1
        print(f"warning: {msg}", file=sys.stderr)

    import torch

    model = torch.jit.load(str(args.jit), map_location=args.device)
    model.eval()
    obs = torch.zeros(1, OBS, dtype=torch.float32, device=args.device)
    extra = torch.zeros(1, EXTRA, dtype=torch.float32, device=args.device)
    with torch.no_grad():
        out = model(obs, extra)
    if tuple(out.shape) != (1, ACTIONS):
        print(f"error: the network returns {tuple(out.shape)}, expected (1, {ACTIONS})", file=sys.stderr)
        return 1

    args.out.parent.mkdir(parents=True, exist_ok=True)
    kwargs = dict(
        input_names=["obs", "extra_hist"],
        output_names=["action"],
        opset_version=17,
        do_constant_folding=True,
        dynamic_axes=None,
    )
    try:
        torch.onnx.export(model, (obs, extra), str(args.out), dynamo=False, **kwargs)
    except TypeError:  # torch < 2.5 has no `dynamo` argument and always uses the legacy exporter
        torch.onnx.export(model, (obs, extra), str(args.out), **kwargs)

    try:
        import onnx
    except ImportError:
        onnx = None
    if onnx is not None:
        m = onnx.load(str(args.out))
        names = [i.name for i in m.graph.input if i.name not in {t.name for t in m.graph.initializer}]
        if names != ["obs", "extra_hist"]:
            print(f"error: exported inputs are {names}; extra_hist must not be pruned", file=sys.stderr)
            return 1
    try:
        import numpy as np
        import onnxruntime as ort
    except ImportError:
        ort = None
    if ort is not None:
        sess = ort.InferenceSession(str(args.out), providers=["CPUExecutionProvider"])
        rng = np.random.default_rng(0)
        worst = 0.0
        for _ in range(3):
            o = rng.standard_normal((1, OBS)).astype(np.float32)
            e = rng.standard_normal((1, EXTRA)).astype(np.float32)
            with torch.no_grad():
                ref = model(torch.from_numpy(o).to(args.device), torch.from_numpy(e).to(args.device)).cpu().numpy()
            got = sess.run(["action"], {"obs": o, "extra_hist": e})[0]
            worst = max(worst, float(np.abs(ref - got).max()))
        print(f"onnxruntime vs TorchScript: max abs diff {worst:.2e}")
        if worst > 1e-4:
            print("error: the ONNX export does not reproduce TorchScript", file=sys.stderr)
            return 1

    sha = hashlib.sha256(args.out.read_bytes()).hexdigest()
    print(f"wrote {args.out} (sha256 {sha})")
    print("To pin it, copy policies/amo.toml and set [network] sha256 to that value.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
