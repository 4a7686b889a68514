"""`swarm render RUN_DIR --at T [T ...]`: the arena of a recorded run at chosen times.

Reads the CSV recording, recording.csv (tick,time_s,robot,x_m,y_m,theta_rad,state,carrying)
and recording_items.csv (tick,item,source,x_m,y_m,carried) when present, from the recording
directory (`swarm render` exports them from RUN_DIR/recording.mcap into a temporary one; default
RUN_DIR), and RUN_DIR/scenario.resolved.yaml; writes RUN_DIR/render_t<T>.png for each time.
"""

import math
import os

import matplotlib.pyplot as plt
from matplotlib.collections import LineCollection, PatchCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

import common

# Colours of the study-1 states (other states get the next free colour, in name order).
STATE_COLOURS = {
    "explore": "#ffd92f",
    "go_to_source": "#1f77b4",
    "leave_source": "#17becf",
    "go_home": "#d62728",
    "leave_home": "#ff9896",
    "grab_item": "#2ca02c",
}
EXTRA_COLOURS = ["#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#7f7f7f", "#ff7f0e", "#aec7e8"]


def _read_frames(path, ticks, fields):
    """Rows of a per-tick CSV whose tick is in `ticks`, as {tick: [row dicts]}; every state seen."""
    frames = {t: [] for t in ticks}
    states = set()
    with open(path) as f:
        header = f.readline().strip().split(",")
        col = {name: i for i, name in enumerate(header)}
        state_i = col.get("state")
        for line in f:
            tick_text = line[: line.find(",")]
            cells = None
            if state_i is not None:
                cells = line.rstrip("\n").split(",")
                states.add(cells[state_i])
            if not tick_text.isdigit() or int(tick_text) not in frames:
                continue
            cells = cells or line.rstrip("\n").split(",")
            frames[int(tick_text)].append({k: cells[col[k]] for k in fields if k in col})
    return frames, states


def _last_tick(path):
    """The last tick of a per-tick CSV (reads the file's tail only)."""
    with open(path, "rb") as f:
        f.seek(0, os.SEEK_END)
        size = f.tell()
        f.seek(max(0, size - 4096))
        lines = [ln for ln in f.read().decode(errors="replace").splitlines() if ln.strip()]
    tick = lines[-1].split(",")[0] if lines else "0"
    return int(tick) if tick.isdigit() else 0


def _state_colours(states):
    colours = {}
    extra = iter(EXTRA_COLOURS * 4)
    for s in sorted(states):
        colours[s] = STATE_COLOURS.get(s) or next(extra)
    return colours


def render(run_dir, times, recording_dir=None):
    """Draws the arena at each time in `times` (s); returns the PNG paths written."""
    recording_dir = recording_dir or run_dir
    recording = os.path.join(recording_dir, "recording.csv")
    if not os.path.exists(recording):
        raise SystemExit(f"error: {recording} not found (run with `swarm run ... --record`)")
    scenario = common.read_scenario(run_dir)
    dt = float(scenario.get("dt_s", 0.1))
    last = _last_tick(recording)
    wanted = {}
    for t in times:
        tick = int(round(t / dt))
        if tick > last or tick < 0:
            print(f"note: t = {t:g} s is outside the recording (0 to {last * dt:g} s); "
                  f"drawing t = {min(max(tick, 0), last) * dt:g} s")
            tick = min(max(tick, 0), last)
        wanted[t] = tick
    ticks = sorted(set(wanted.values()))
    frames, states = _read_frames(recording, ticks,
                                  ["robot", "x_m", "y_m", "theta_rad", "state", "carrying"])
    items_path = os.path.join(recording_dir, "recording_items.csv")
    items = {}
    if os.path.exists(items_path):
        items, _ = _read_frames(items_path, ticks, ["item", "source", "x_m", "y_m", "carried"])
    colours = _state_colours(states)
    robot_r = float((scenario.get("robots", {}) or {}).get("radius_m", 0.085))
    name = os.path.basename(os.path.normpath(run_dir))
    paths = []
    for t, tick in sorted(wanted.items()):
        path = os.path.join(run_dir, f"render_t{tick * dt:g}.png")
        if path in paths:
            continue
        _draw_frame(path, scenario, frames[tick], items.get(tick, []), colours, robot_r,
                    f"{name}: t = {tick * dt:.1f} s (tick {tick}), {len(frames[tick])} robots")
        paths.append(path)
    return paths


def _draw_frame(path, scenario, robots, items, colours, robot_r, title):
    fig, ax = plt.subplots(figsize=(9.0, 7.6), dpi=160)
    common.draw_arena(ax, scenario)
    ground = [(float(i["x_m"]), float(i["y_m"])) for i in items if i.get("carried", "0") != "1"]
    if ground:
        item_r = 0.05
        sources = scenario.get("sources", []) or []
        if sources:
            item_r = float(sources[0].get("item_radius_m", item_r))
        ax.add_collection(PatchCollection([Circle(p, item_r) for p in ground], fc="#8c510a",
                                          ec="black", lw=0.3, zorder=3))
    discs, faces, headings, carried = [], [], [], []
    counts = {}
    for r in robots:
        x, y, th = float(r["x_m"]), float(r["y_m"]), float(r["theta_rad"])
        discs.append(Circle((x, y), robot_r))
        faces.append(colours.get(r.get("state", ""), "#9e9e9e"))
        tip = (x + 1.5 * robot_r * math.cos(th), y + 1.5 * robot_r * math.sin(th))
        headings.append([(x, y), tip])
        if r.get("carrying") == "1":  # the item sits in the gripper, in front of the robot
            carried.append((x + 1.6 * robot_r * math.cos(th), y + 1.6 * robot_r * math.sin(th)))
        counts[r.get("state", "")] = counts.get(r.get("state", ""), 0) + 1
    ax.add_collection(PatchCollection(discs, fc=faces, ec="black", lw=0.4, zorder=4))
    ax.add_collection(LineCollection(headings, colors="black", linewidths=1.0, zorder=5))
    if carried:
        ax.scatter(*zip(*carried), s=7, c="#8c510a", marker="o", zorder=6, ec="black", lw=0.3)
    handles = [Line2D([], [], marker="o", ls="", mfc=colours[s], mec="black", ms=8,
                      label=f"{s or '(none)'}: {counts.get(s, 0)}") for s in sorted(colours)]
    if carried:
        handles.append(Line2D([], [], marker="o", ls="", mfc="#8c510a", mec="black", ms=4,
                              label=f"carrying an item: {len(carried)}"))
    states = ax.legend(handles=handles, title="robot state", loc="upper left",
                       bbox_to_anchor=(1.01, 1.0), fontsize=8, title_fontsize=9, frameon=False)
    ax.add_artist(states)
    types = {s.get("type", "painted") for s in scenario.get("sources", []) or []}
    areas = [Line2D([], [], marker="o", ls="", mfc="black", mec="black", ms=10, label="nest")]
    if "painted" in types:
        areas.append(Line2D([], [], marker="o", ls="", mfc="#a0a0a0", mec="#a0a0a0", ms=10,
                            label="painted source"))
    if "items" in types:
        areas.append(Line2D([], [], marker="o", ls="", mfc="#d9d9d9", mec="#d9d9d9", ms=10,
                            label="item source"))
        areas.append(Line2D([], [], marker="o", ls="", mfc="#8c510a", mec="black", ms=5,
                            label="item"))
    areas += [Line2D([], [], lw=2.5, color="#404040", label="arena wall"),
              Line2D([], [], lw=1.0, color="black", label="robot heading")]
    areas = ax.legend(handles=areas, title="arena", loc="lower left", bbox_to_anchor=(1.01, 0.0),
                      fontsize=8, title_fontsize=9, frameon=False)
    ax.set_title(title)
    ax.grid(True, color="#eeeeee", lw=0.5, zorder=0)
    fig.tight_layout()
    fig.savefig(path, bbox_inches="tight", bbox_extra_artists=[states, areas])
    plt.close(fig)
