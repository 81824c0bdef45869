"""Bird's-eye rendering in the spirit of the paper's figures: lanes, the route, actors coloured
by class, and the current plan (path as a line, waypoints as dots). matplotlib, headless."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from highway_env.road.lane import LineType  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from plantrl.envs.actors import Behaviour, Kind  # noqa: E402
from plantrl.envs.plan import PlanExecutor  # noqa: E402
from plantrl.envs.world import World  # noqa: E402

KIND_COLOUR = {
    Kind.EGO: "#d62728",
    Kind.CAR: "#1f77b4",
    Kind.PARKED_CAR: "#7f7f7f",
    Kind.CONE: "#ff7f0e",
    Kind.WARNING_SIGN: "#ffd700",
    Kind.FENCE: "#8c564b",
    Kind.PEDESTRIAN: "#17becf",
    Kind.EMERGENCY_CAR: "#ff00ff",
    Kind.STOP_SIGN: "#b00000",
}
LIGHT_COLOUR = {0: "#2ca02c", 1: "#ffbf00", 2: "#d62728"}  # rules.Light: green, yellow, red
WRECK_COLOUR = "#000000"


def _lane_edges(world: World, lane: int, step: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    table = world.lanes
    s = np.append(np.arange(0.0, table.length[lane], step), table.length[lane])
    w = table.width[lane] / 2
    ids = np.full(s.shape, lane)
    return table.position(ids, s, np.full(s.shape, w)), table.position(ids, s, np.full(s.shape, -w))


def draw_world(
    ax,
    world: World,
    executor: PlanExecutor | None = None,
    view_m: float = 80.0,
    centre: np.ndarray | None = None,
    attention: np.ndarray | None = None,
) -> None:
    """Draw the world on a matplotlib axis, centred on the ego (or ``centre``)."""
    table = world.lanes
    for lane in range(table.n):
        left, right = _lane_edges(world, lane)
        ax.fill(
            np.concatenate([left[:, 0], right[::-1, 0]]),
            np.concatenate([left[:, 1], right[::-1, 1]]),
            color="#e6e6e6",
            zorder=0,
            linewidth=0,
        )
        for edge, line in ((left, table.left_line[lane]), (right, table.right_line[lane])):
            if line == LineType.NONE:
                continue
            style = "--" if line == LineType.STRIPED else "-"
            ax.plot(edge[:, 0], edge[:, 1], style, color="#555555", linewidth=0.8, zorder=1)
    if world.route is not None:
        ax.plot(
            world.route.points[:, 0],
            world.route.points[:, 1],
            color="#2ca02c",
            alpha=0.35,
            linewidth=3,
            zorder=2,
        )
    a = world.actors
    corners = a.corners()
    light_of_row = {}
    if world.rules is not None:
        light_of_row = {
            int(r): int(s) for r, s in zip(world.rules.line_rows, world.rules.lights, strict=True)
        }
    for row in np.flatnonzero(a.alive):
        kind = Kind(int(a.kind[row]))
        if a.behaviour[row] == Behaviour.WRECK:
            colour = WRECK_COLOUR
        elif kind == Kind.TRAFFIC_LIGHT:
            colour = LIGHT_COLOUR[light_of_row.get(int(row), 2)]
        else:
            colour = KIND_COLOUR[kind]
        alpha = 0.9 if attention is None or row == world.ego else 0.25 + 0.75 * float(attention[row])
        ax.add_patch(
            Polygon(
                corners[row],
                closed=True,
                facecolor=colour,
                edgecolor="black",
                linewidth=0.5,
                alpha=alpha,
                zorder=3,
            )
        )
    if executor is not None and executor.path_world is not None:
        p = executor.path_world
        ax.plot(p[:, 0], p[:, 1], color="#9467bd", linewidth=1.5, zorder=4)
        if executor.waypoints_world is not None:
            wp = executor.waypoints_world
            ax.scatter(wp[:, 0], wp[:, 1], s=10, color="#e377c2", zorder=5)
    if centre is None:
        centre = a.position[world.ego] if world.ego is not None else a.position.mean(axis=0)
    x0, x1 = ax.get_position().x0, ax.get_position().x1
    y0, y1 = ax.get_position().y0, ax.get_position().y1
    fig_w, fig_h = ax.figure.get_size_inches()
    aspect = ((y1 - y0) * fig_h) / max((x1 - x0) * fig_w, 1e-9)
    ax.set_xlim(centre[0] - view_m / 2, centre[0] + view_m / 2)
    ax.set_ylim(centre[1] - view_m * aspect / 2, centre[1] + view_m * aspect / 2)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xticks([])
    ax.set_yticks([])


def render_world(
    world: World, executor: PlanExecutor | None, size: tuple[int, int], view_m: float
) -> np.ndarray:
    """An (H, W, 3) uint8 bird's-eye image."""
    dpi = 100
    fig = plt.figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    ax = fig.add_axes((0, 0, 1, 1))
    draw_world(ax, world, executor, view_m)
    if world.ego is not None:
        e = world.ego
        ax.set_title(f"t={world.t:5.2f}s  v={world.actors.speed[e] * 3.6:5.1f} km/h", fontsize=8, y=0.93)
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()  # type: ignore[attr-defined]
    plt.close(fig)
    return image
