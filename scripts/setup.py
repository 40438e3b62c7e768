#!/usr/bin/env python3
"""Idempotent setup for wbhold. Standard library only.

1. MuJoCo 3.17.0's shared library, from the `mujoco==3.17.0` wheel on PyPI, unpacked into
   `.deps/mujoco/` (git-ignored) with a `libmujoco.so` link, which `.cargo/config.toml` hands to
   mujoco-rs as MUJOCO_DYNAMIC_LINK_DIR.
2. A Python virtualenv in `.deps/venv` with the MCAP reader and Foxglove protobuf schemas that the
   tests use to validate logs independently of the Rust `mcap` crate, plus the MuJoCo Python
   bindings (installed from the same wheel) to check that exported MJCF loads unchanged.
3. Robot assets: `WBHOLD_ASSETS` if set, else `.deps/assets/`, filled from the upstream
   repositories at the pinned commits when absent. Either way every file is checked against
   `models/assets.sha256`.
4. Locomotion policy weights: `WBHOLD_POLICIES` if set, else `.deps/policies/`, filled the same
   way from `policies/weights.sha256` (HOMIE's `deploy.onnx` as published, and its licence, which
   is printed: CC BY-NC 4.0, non-commercial use only). Never committed.

`WBHOLD_MIRROR` (a folder or URL laid out like raw.githubusercontent.com, i.e.
`owner/repo/commit/path`) replaces GitHub for both fetches: for machines without a route to it,
and for the fresh-clone test, which fetches from a local mirror.

Run it as often as you like: each step is skipped when its result is already in place.
"""

import hashlib
import os
import platform
import shutil
import subprocess
import sys
import urllib.request
import venv
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DEPS = REPO / ".deps"
MUJOCO_VERSION = "3.17.0"
MANIFEST = REPO / "models" / "assets.sha256"
WEIGHTS = REPO / "policies" / "weights.sha256"
# The GitHub repository of each source named in the manifests (fetched only when no local copy
# exists).
SOURCES = {
    "menagerie": "google-deepmind/mujoco_menagerie",
    "unitree_mujoco": "unitreerobotics/unitree_mujoco",
    "openhomie": "InternRobotics/OpenHomie",
}
RAW = "https://raw.githubusercontent.com"
PY_PACKAGES = ["mcap==1.6.0", "mcap-protobuf-support==0.6.0", "foxglove-schemas-protobuf==0.4.0",
               "matplotlib==3.11.2"]


def say(msg: str) -> None:
    print(f"[setup] {msg}", flush=True)


def fail(msg: str) -> "None":
    print(f"[setup] error: {msg}", file=sys.stderr, flush=True)
    sys.exit(1)


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def wheel_platform() -> str:
    machine = platform.machine().lower()
    if machine in ("x86_64", "amd64"):
        return "manylinux_2_28_x86_64"
    if machine in ("aarch64", "arm64"):
        return "manylinux_2_28_aarch64"
    fail(f"no MuJoCo {MUJOCO_VERSION} Linux wheel for machine '{machine}'")
    return ""


def setup_mujoco() -> Path:
    lib_dir = DEPS / "mujoco" / "lib"
    so = lib_dir / f"libmujoco.so.{MUJOCO_VERSION}"
    link = lib_dir / "libmujoco.so"
    if so.is_file() and link.is_symlink():
        say(f"MuJoCo {MUJOCO_VERSION}: present in {lib_dir}")
        return DEPS / "wheel"
    wheel_dir = DEPS / "wheel"
    wheel_dir.mkdir(parents=True, exist_ok=True)
    wheels = sorted(wheel_dir.glob(f"mujoco-{MUJOCO_VERSION}-*.whl"))
    if not wheels:
        say(f"downloading the mujoco=={MUJOCO_VERSION} wheel from PyPI")
        # Pin interpreter and platform so the result does not depend on the local Python:
        # the shared library inside is the same for every CPython tag.
        cmd = [
            sys.executable, "-m", "pip", "download", "--no-deps", "--only-binary=:all:",
            "--platform", wheel_platform(), "--python-version", "3.11", "--implementation", "cp",
            "--abi", "cp311", "-d", str(wheel_dir), f"mujoco=={MUJOCO_VERSION}",
        ]
        subprocess.run(cmd, check=True)
        wheels = sorted(wheel_dir.glob(f"mujoco-{MUJOCO_VERSION}-*.whl"))
    if not wheels:
        fail(f"pip did not produce a mujoco-{MUJOCO_VERSION} wheel in {wheel_dir}")
    say(f"unpacking {wheels[0].name}")
    tmp = DEPS / "mujoco.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    with zipfile.ZipFile(wheels[0]) as z:
        members = [m for m in z.namelist()
                   if m.startswith("mujoco/libmujoco") or m.startswith("mujoco/include/")
                   or m.startswith("mujoco/plugin/")]
        z.extractall(tmp, members)
    out = DEPS / "mujoco"
    shutil.rmtree(out, ignore_errors=True)
    (out / "lib").mkdir(parents=True)
    shutil.move(str(tmp / "mujoco" / f"libmujoco.so.{MUJOCO_VERSION}"), out / "lib")
    if (tmp / "mujoco" / "include").is_dir():
        shutil.move(str(tmp / "mujoco" / "include"), out / "include")
    if (tmp / "mujoco" / "plugin").is_dir():
        shutil.move(str(tmp / "mujoco" / "plugin"), out / "plugin")
    shutil.rmtree(tmp, ignore_errors=True)
    os.symlink(f"libmujoco.so.{MUJOCO_VERSION}", out / "lib" / "libmujoco.so")
    say(f"MuJoCo {MUJOCO_VERSION}: {out / 'lib'}")
    return wheel_dir


def setup_venv(wheel_dir: Path) -> None:
    vdir = DEPS / "venv"
    py = vdir / "bin" / "python"
    stamp = vdir / ".wbhold-packages"
    wanted = "\n".join(PY_PACKAGES + [f"mujoco=={MUJOCO_VERSION}"]) + "\n"
    if py.exists() and stamp.exists() and stamp.read_text() == wanted:
        say("python venv: present")
        return
    say(f"creating python venv in {vdir}")
    if not py.exists():
        venv.EnvBuilder(with_pip=True, clear=True).create(vdir)
    pip = [str(py), "-m", "pip", "install", "--disable-pip-version-check", "-q"]
    subprocess.run(pip + PY_PACKAGES, check=True)
    # The MuJoCo bindings for checking exported MJCF. The wheel we already have is tagged for
    # CPython 3.11: use it when the venv's Python matches, otherwise let pip pick the right one.
    local = sorted(wheel_dir.glob(f"mujoco-{MUJOCO_VERSION}-cp311-*.whl"))
    vpy = subprocess.run([str(py), "-c", "import sys;print(sys.version_info[:2]==(3,11))"],
                         capture_output=True, text=True, check=True).stdout.strip()
    target = str(local[0]) if local and vpy == "True" else f"mujoco=={MUJOCO_VERSION}"
    subprocess.run(pip + [target], check=True)
    stamp.write_text(wanted)


def read_manifest(manifest: Path):
    rows = []
    for n, line in enumerate(manifest.read_text().splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        parts = line.split()
        if len(parts) != 4:
            fail(f"{manifest}:{n}: expected 'sha256 bytes path source@commit:path'")
        digest, size, path, source = parts
        src_name, _, rest = source.partition("@")
        commit, _, up_path = rest.partition(":")
        if src_name not in SOURCES:
            fail(f"{manifest}:{n}: unknown source '{src_name}' (known: {', '.join(SOURCES)})")
        rows.append((digest, int(size), path, src_name, commit, up_path))
    return rows


def upstream_url(src_name: str, commit: str, up_path: str) -> str:
    base = os.environ.get("WBHOLD_MIRROR") or RAW
    if "://" not in base:
        base = Path(base).resolve().as_uri()
    return f"{base.rstrip('/')}/{SOURCES[src_name]}/{commit}/{up_path}"


def verified(p: Path, size: int, digest: str) -> bool:
    return p.is_file() and p.stat().st_size == size and sha256(p) == digest


def fetch_missing(rows, root: Path, what: str, env_var: str) -> int:
    """Fetches every row that is absent or wrong under `root`, checking its sha256."""
    fetched = 0
    for digest, size, path, src_name, commit, up_path in rows:
        p = root / path
        if verified(p, size, digest):
            continue
        url = upstream_url(src_name, commit, up_path)
        say(f"{what}: fetching {path} from {url}")
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_suffix(p.suffix + ".part")
        try:
            with urllib.request.urlopen(url, timeout=60) as r, open(tmp, "wb") as f:
                shutil.copyfileobj(r, f)
        except Exception as e:  # noqa: BLE001 - report any network failure the same way
            tmp.unlink(missing_ok=True)
            fail(f"could not fetch {url}: {e}\nSet {env_var} to a local copy, or WBHOLD_MIRROR to "
                 "a mirror of the upstream repositories (owner/repo/commit/path).")
        got = sha256(tmp)
        if got != digest:
            tmp.unlink()
            fail(f"{url}: sha256 {got}, expected {digest} (pinned in the manifest)")
        tmp.replace(p)
        fetched += 1
    return fetched


def setup_assets() -> None:
    rows = read_manifest(MANIFEST)
    env = os.environ.get("WBHOLD_ASSETS")
    if env:
        root = Path(env).resolve()
        say(f"assets: checking WBHOLD_ASSETS={root}")
        bad = []
        for digest, size, path, *_ in rows:
            p = root / path
            if not p.is_file():
                bad.append(f"missing {p}")
            elif not verified(p, size, digest):
                bad.append(f"sha256 mismatch {p}")
        if bad:
            fail("WBHOLD_ASSETS does not hold the pinned assets:\n  " + "\n  ".join(bad[:20])
                 + "\nUnset WBHOLD_ASSETS to fetch them into .deps/assets, or point it at a copy "
                 "laid out like models/assets.sha256 says.")
        say(f"assets: {len(rows)} files verified")
        return
    root = DEPS / "assets"
    fetched = fetch_missing(rows, root, "assets", "WBHOLD_ASSETS")
    say(f"assets: {len(rows)} files verified in {root} ({fetched} fetched)")


# A hand-converted HOMIE copy (batch 1, I/O renamed) that policies/homie.toml also accepts.
HOMIE_CONVERTED = "homie/homie_policy.onnx"


def setup_policies() -> None:
    rows = read_manifest(WEIGHTS)
    env = os.environ.get("WBHOLD_POLICIES")
    if env:
        root = Path(env).resolve()
        bad = [f"sha256 mismatch {root / path}" for digest, size, path, *_ in rows
               if (root / path).is_file() and not verified(root / path, size, digest)]
        if bad:
            fail("WBHOLD_POLICIES holds files that differ from policies/weights.sha256:\n  "
                 + "\n  ".join(bad) + "\nUnset WBHOLD_POLICIES to fetch them into "
                 ".deps/policies.")
        if (root / "homie" / "deploy.onnx").is_file() or (root / HOMIE_CONVERTED).is_file():
            say(f"policies: HOMIE weights found in WBHOLD_POLICIES={root}")
        else:
            say(f"policies: WBHOLD_POLICIES={root} has no homie/deploy.onnx: the walking tasks "
                "will stop with an error naming it (unset WBHOLD_POLICIES to fetch it)")
    else:
        root = DEPS / "policies"
        fetched = fetch_missing(rows, root, "policies", "WBHOLD_POLICIES")
        say(f"policies: {len(rows)} files verified in {root} ({fetched} fetched)")
    licence = root / "homie" / "LICENSE"
    say("policies: HOMIE's weights are licensed CC BY-NC 4.0 (non-commercial use only)"
        + (f", see {licence}" if licence.is_file() else "")
        + "; wbhold loads them, never redistributes them")


def main() -> None:
    wheel_dir = setup_mujoco()
    setup_venv(wheel_dir)
    setup_assets()
    setup_policies()


if __name__ == "__main__":
    main()
