"""Same seed, same run: each tree's ink and drawing series as digests, to show a change left behaviour alone.

Runs every tree (default: ``trees/*.yaml`` and ``trees/ablations/*.yaml``) at one seed, each
in its own ``drawbot-exec`` process, and prints per tree the exit status, the SHA-256 of
``ink.json`` and ``samples.json`` (first 12 hex digits) and each layer's coverage, mean
deviation and force in band. ``--json FILE`` keeps the rows; ``--compare FILE`` runs the same
trees again and says, per tree, whether ink and samples are the same as in FILE (exit 1 when
any differs). Runs are deterministic, on a busy machine too: a refactor shows it changed
nothing by an unchanged table, and a change of behaviour shows which trees it moved.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from drawbot.bench.sweep import run_tree
from drawbot.errors import ConfigError

DEFAULT_TREES = ("trees/*.yaml", "trees/ablations/*.yaml")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trees", nargs="*", help="tree YAML files (default: trees/*.yaml and trees/ablations/*.yaml)")
    parser.add_argument("--seed", type=int, default=0, help="the run seed (default 0)")
    parser.add_argument("--jobs", type=int, default=2, help="parallel processes (default 2)")
    parser.add_argument("--out", type=Path, default=Path("runs/digests"), help="folder of the run folders")
    parser.add_argument("--json", type=Path, default=None, metavar="FILE", help="write one row per tree")
    parser.add_argument("--compare", type=Path, default=None, metavar="FILE",
                        help="rows written by --json earlier: say per tree whether the run is the same")


def file_digest(path: Path) -> str | None:
    """The first 12 hex digits of the SHA-256 of the file at ``path``; None when it is absent."""
    return hashlib.sha256(path.read_bytes()).hexdigest()[:12] if path.is_file() else None


def tree_row(tree: str, seed: int, out: Path) -> dict[str, Any]:
    """Run ``tree`` at ``seed`` into a folder under ``out`` and describe what it left."""
    folder = out / tree.replace("/", "_").removesuffix(".yaml")
    metrics, status, wall, last = run_tree(tree, seed, folder)
    row: dict[str, Any] = {"tree": tree, "seed": seed, "exit": status, "wall_s": round(wall, 1),
                           "ink": file_digest(folder / "ink.json"), "samples": file_digest(folder / "samples.json"),
                           "success": False, "layers": [], "reason": last}
    if metrics is not None:
        row.update(success=bool(metrics["success"]), reason=metrics.get("failure_reason", ""),
                   layers=[{"pen": layer["pen"], "coverage": round(layer["coverage"], 4),
                            "mean_dev_mm": round(layer["mean_dev_mm"], 3),
                            "force_in_band": round(layer.get("force_in_band") or 0.0, 3)}
                           for layer in metrics.get("layers", [])])
    return row


def differences(before: list[dict[str, Any]], after: list[dict[str, Any]]) -> dict[str, str]:
    """Per tree of ``after``, what differs from its row in ``before`` ("" when nothing does):
    the ink, the drawing series, the exit status, or the tree missing from ``before``."""
    earlier = {(r["tree"], r["seed"]): r for r in before}
    out: dict[str, str] = {}
    for r in after:
        b = earlier.get((r["tree"], r["seed"]))
        if b is None:
            out[r["tree"]] = f"not in the earlier rows at seed {r['seed']}"
            continue
        what = [name for name in ("ink", "samples", "exit") if b.get(name) != r.get(name)]
        out[r["tree"]] = ", ".join(what)
    return out


def _trees(args: argparse.Namespace) -> list[str]:
    trees = list(args.trees) or sorted(str(p) for pattern in DEFAULT_TREES for p in Path().glob(pattern))
    missing = [t for t in trees if not Path(t).is_file()]
    if missing:
        raise ConfigError(f"tree file '{missing[0]}' not found")
    if not trees:
        raise ConfigError("no trees given and none under trees/")
    return trees


def run(args: argparse.Namespace) -> int:
    if args.jobs < 1:
        raise ConfigError("--jobs must be at least 1")
    before = None
    if args.compare is not None:
        if not args.compare.is_file():
            raise ConfigError(f"--compare file '{args.compare}' not found")
        before = json.loads(args.compare.read_text())
    trees = _trees(args)
    args.out.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(lambda t: tree_row(t, args.seed, args.out), trees))
    diff = differences(before, rows) if before is not None else {}
    print(f"digests of {len(rows)} trees at seed {args.seed}" + (f", against {args.compare}" if before else ""))
    print(f"{'tree':<40} {'exit':>4} {'ink':>12} {'samples':>12}  {'same' if before is not None else 'layers'}")
    for r in rows:
        layers = "; ".join(f"{la['pen']} {la['coverage'] * 100:.1f}% {la['mean_dev_mm']:.3f}mm" for la in r["layers"])
        tail = ("yes" if not diff[r["tree"]] else f"no: {diff[r['tree']]}") if before is not None else layers
        print(f"{r['tree']:<40} {r['exit']:>4} {r['ink'] or '-':>12} {r['samples'] or '-':>12}  {tail}")
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1))
    if before is not None:
        changed = sum(1 for v in diff.values() if v)
        print(f"same: {len(rows) - changed}/{len(rows)}")
        return 1 if changed else 0
    return 0
