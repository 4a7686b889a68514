#!/usr/bin/env python3
"""Plots of swarmsim runs and experiments (called by `swarm plot` and `swarm render`).

  swarm_plot.py plot DIR                 study-1 figures of an experiment directory -> DIR/plots/
  swarm_plot.py render RUN_DIR --at T..  the arena of a recorded run -> RUN_DIR/render_t<T>.png

Needs Python 3 with numpy, matplotlib and PyYAML. See docs/experiments.md.
"""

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
    args = parser.parse_args(argv)

    if args.command == "render":
        import render

        for path in render.render(args.run_dir, args.at):
            print(path)
        return 0

    import study1

    if not os.path.exists(os.path.join(args.dir, "results.csv")):
        print(f"error: {args.dir}/results.csv not found (run `swarm experiment ... --out "
              f"{args.dir}` first)", file=sys.stderr)
        return 1
    written, skipped = study1.plot_all(args.dir)
    for reason in skipped:
        print(f"skipped: {reason}")
    for path in written:
        print(path)
    if not written:
        print("no figure applies to this experiment", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
