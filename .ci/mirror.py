#!/usr/bin/env python3
"""Builds a local mirror of the upstream files that scripts/setup.py fetches.

Usage: .ci/mirror.py ASSETS POLICIES OUT

ASSETS and POLICIES are folders laid out like models/assets.sha256 and policies/weights.sha256
say (what CI's WBHOLD_ASSETS / WBHOLD_POLICIES point at). OUT becomes a tree laid out like
raw.githubusercontent.com, `owner/repo/commit/path`, of symbolic links into them, for
`WBHOLD_MIRROR=OUT python3 scripts/setup.py` on a machine without a route to GitHub. The digests
are not checked here: setup checks every fetched file against the manifests.
"""

import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "scripts"))
import setup  # noqa: E402  (the manifests' reader and the sources' repositories)


def main() -> None:
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    assets, policies, out = (Path(a).resolve() for a in sys.argv[1:])
    count = 0
    for manifest, root in ((setup.MANIFEST, assets), (setup.WEIGHTS, policies)):
        for _digest, _size, path, src_name, commit, up_path in setup.read_manifest(manifest):
            src = root / path
            if not src.is_file():
                sys.exit(f"mirror: {src} is missing")
            dst = out / setup.SOURCES[src_name] / commit / up_path
            dst.parent.mkdir(parents=True, exist_ok=True)
            if dst.is_symlink() or dst.exists():
                dst.unlink()
            os.symlink(src, dst)
            count += 1
    print(f"mirror: {count} files linked under {out}")


if __name__ == "__main__":
    main()
