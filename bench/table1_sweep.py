"""Wall time of the whole Table I experiment: 3 modalities x 10 simulated trials.

Runs ``proxexp run +experiment=table1`` exactly as a user would (joblib launcher, both
cores, analysis at the end) into a fresh sweep folder and reports the wall time against the
5-minute target (design §8), the summed per-trial wall times (what one core would need), and
Table I from the sweep's own analysis.

With ``--baseline REF`` it runs the same sweep with commit ``REF``'s code (from a temporary
worktree) and with this tree's, ``--repeats`` times each (2 by default), in turns: baseline,
this tree, this tree, baseline, ... (a shared machine's speed drifts by a half over minutes,
and the turns weigh that on both alike). It ends with ``pair_ratios=...`` (each turn's pair)
and ``table1_wall_s=A baseline_wall_s=B ratio_vs_baseline=B/A``, the mean walls and how many
times faster this tree is. Trials are the same bytes on both sides where the change kept
them, so both sweeps do the same work.

    python bench/table1_sweep.py [--out DIR] [--baseline REF [--repeats 2]] [EXTRA OVERRIDES...]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import baseline
import pandas as pd

TARGET_S = 300.0


def sweep(out: Path, extra: list[str], tree: Path | None = None) -> tuple[float, pd.DataFrame]:
    """Run the Table I sweep into ``out`` with ``tree``'s code (this tree's when None):
    its wall time [s] and its pooled ``trials.csv``."""
    command = [
        sys.executable,
        "-m",
        "proxexp.cli",
        "run",
        "+experiment=table1",
        f"hydra.sweep.dir={out}",
        *extra,
    ]
    env = dict(os.environ) if tree is None else dict(os.environ, PYTHONPATH=str(tree))
    print("$", " ".join(command[2:]), f"({'this tree' if tree is None else 'baseline'})")
    sys.stdout.flush()
    start = time.perf_counter()
    subprocess.run(command, check=True, env=env, cwd=tree)
    wall = time.perf_counter() - start
    trials = pd.concat(
        [pd.read_csv(path) for path in sorted(out.glob("*/trials.csv"))], ignore_index=True
    )
    return wall, trials


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="sweep folder (default: a temp dir)")
    parser.add_argument("--baseline", metavar="REF", help="a commit to time the sweep against")
    parser.add_argument(
        "--repeats",
        type=int,
        default=2,
        help="with --baseline: sweeps of each side, in turns (ABBA); the walls are their means",
    )
    args, extra = parser.parse_known_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="table1_")) / "sweep"
    if args.baseline:
        ours_walls, theirs_walls = [], []
        with baseline.checked_out(args.baseline) as tree:
            theirs_extra = baseline.as_named_in(tree, extra)
            for r in range(args.repeats):
                # Pairs in turn, ABBA: a machine that slows or speeds up over the run weighs
                # on both sides alike.
                sides = ("baseline", "ours") if r % 2 == 0 else ("ours", "baseline")
                for side in sides:
                    if side == "baseline":
                        folder = out.with_name(f"{out.name}_baseline_{r}")
                        theirs_walls.append(sweep(folder, theirs_extra, tree)[0])
                    else:
                        wall, trials = sweep(out.with_name(f"{out.name}_{r}"), extra)
                        ours_walls.append(wall)
        per_trial = trials["wall_time_s"]
        ours, theirs = sum(ours_walls) / len(ours_walls), sum(theirs_walls) / len(theirs_walls)
        pairs = ",".join(f"{b / a:.2f}" for a, b in zip(ours_walls, theirs_walls, strict=True))
        print(
            f"trials={len(trials)} per_trial_wall_s={per_trial.mean():.1f} "
            f"repeats={args.repeats} pair_ratios={pairs} "
            f"table1_wall_s={ours:.0f} baseline_wall_s={theirs:.0f} "
            f"ratio_vs_baseline={theirs / ours:.2f}"
        )
        return
    wall, trials = sweep(out, extra)
    print(f"sweep folder: {out}")
    print((out / "analysis" / "table1.md").read_text())
    per_trial = trials["wall_time_s"]
    print(
        f"trials={len(trials)} per_trial_wall_s={per_trial.mean():.1f}±{per_trial.std():.1f} "
        f"summed_trial_wall_s={per_trial.sum():.0f}"
    )
    print(f"table1_wall_s={wall:.0f} target_s={TARGET_S:.0f} ratio={wall / TARGET_S:.2f}")


if __name__ == "__main__":
    main()
