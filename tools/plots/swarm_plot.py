#!/usr/bin/env python3
"""Plots of swarmsim runs and experiments (called by `swarm plot` and `swarm render`).

  swarm_plot.py plot DIR                 figures of an experiment directory -> DIR/plots/
  swarm_plot.py render RUN_DIR --at T..  the arena of a recorded run -> RUN_DIR/render_t<T>.png
  swarm_plot.py model STUDY ARGS..       a study module's model (its main(["model", ARGS..]))

Which figures: every module of this folder that declares MEASURES (the measure names it draws,
e.g. study1.py: {"social_odometry"}) and plot_all(exp_dir) -> (written, skipped), when the
experiment's runs ran one of those measures (summary.json "measures"). A new study adds its
module here; nothing else changes.

Needs Python 3 with numpy, matplotlib and PyYAML. See docs/experiments.md.
"""

import glob
import importlib
import json

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import matplotlib  # noqa: E402

matplotlib.use("Agg")


def main(argv=None):
    parser = argparse.ArgumentParser(prog="swarm_plot.py", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plot", help="draw the figures of an experiment directory")
    p.add_argument("dir", help="experiment directory (results.csv, runs/)")
    r = sub.add_parser("render", help="draw the arena of a recorded run at chosen times")
    r.add_argument("run_dir", help="run directory (recording.csv, scenario.resolved.yaml)")
    r.add_argument("--at", type=float, nargs="+", required=True, help="simulated times, s")
    r.add_argument("--recording-dir", help="directory of recording.csv and recording_items.csv "
                   "(default RUN_DIR; `swarm render` exports them from recording.mcap)")
    m = sub.add_parser("model", help="run a study module's model (e.g. study2 DIR)")
    m.add_argument("study", help="module of this folder, e.g. study2")
    m.add_argument("args", nargs=argparse.REMAINDER, help="its arguments")
    args = parser.parse_args(argv)

    if args.command == "model":
        if args.study not in [mod.__name__ for mod in plot_modules()]:
            print(f"error: no study module '{args.study}' with a model here", file=sys.stderr)
            return 2
        module = importlib.import_module(args.study)
        if not hasattr(module, "main"):
            print(f"error: {args.study} has no model", file=sys.stderr)
            return 2
        return module.main(["model"] + args.args)

    if args.command == "render":
        import render

        for path in render.render(args.run_dir, args.at, args.recording_dir):
            print(path)
        return 0

    if not os.path.exists(os.path.join(args.dir, "results.csv")):
        print(f"error: {args.dir}/results.csv not found (run `swarm experiment ... --out "
              f"{args.dir}` first)", file=sys.stderr)
        return 2  # refused input (README.md, "Exit codes")
    ran = measures_of(args.dir)
    written, skipped = [], []
    for module in plot_modules():
        if ran & module.MEASURES:
            w, s = module.plot_all(args.dir)
            written += w
            skipped += s
    if not ran:
        skipped.append("no run of this experiment has a summary.json naming its measures")
    for reason in skipped:
        print(f"skipped: {reason}")
    for path in written:
        print(path)
    if not written:
        print("no figure applies to this experiment", file=sys.stderr)
    return 0


def measures_of(exp_dir):
    """The measures that ran in the experiment's runs (from their summary.json files)."""
    ran = set()
    for path in sorted(glob.glob(os.path.join(exp_dir, "runs", "*", "summary.json")))[:50]:
        try:
            with open(path) as f:
                ran.update(json.load(f).get("measures", []))
        except (OSError, ValueError):
            continue
    return ran


def plot_modules():
    """Every module of this folder that declares MEASURES and plot_all."""
    here = os.path.dirname(os.path.abspath(__file__))
    modules = []
    for path in sorted(glob.glob(os.path.join(here, "*.py"))):
        name = os.path.splitext(os.path.basename(path))[0]
        if name in ("swarm_plot", "common", "render"):
            continue
        module = importlib.import_module(name)
        if hasattr(module, "MEASURES") and hasattr(module, "plot_all"):
            modules.append(module)
    return modules


if __name__ == "__main__":
    sys.exit(main())
