"""Turn SUMO's raw outputs into the NGSIM-shaped files: trajectories.csv, signals.csv, map.yaml.

Inputs are SUMO's column-format fcd output (front-bumper centre, SI) and its
``SaveTLSSwitchStates`` log (one line per switch). Everything is vectorised with numpy; the
only US units are produced here, at the NGSIM edge.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml

from yieldpred_ros.core.errors import SimulationError
from yieldpred_ros.core.types import Direction, Movement
from yieldpred_ros.data.ngsim_schema import FRAME_PERIOD_MS, FT_PER_M, SIGNAL_COLUMNS, TRAJECTORY_COLUMNS
from yieldpred_ros.data.sumo_demand import PlannedVehicle
from yieldpred_ros.data.sumo_network import CorridorNetwork, node_id

#: Global_Time of the first recorded frame [ms since the epoch]; an NGSIM-Lankershim-like instant.
T0_MS = 1118846980000
#: Global_X/Global_Y = Local_X/Local_Y + this offset [ft] (no rotation, unlike real NGSIM).
GLOBAL_OFFSET_FT = (6451000.0, 1873000.0)
#: Time_Headway written for a vehicle that is (effectively) stopped, NGSIM convention [s].
STOPPED_TIME_HEADWAY_S = 9999.99
#: Below this speed a vehicle counts as stopped (SUMO's Krauss creeps at ~0.003 m/s) [m/s].
STOPPED_SPEED_MPS = 0.1

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]

_FORMATS = {
    "Local_X": "%.3f",
    "Local_Y": "%.3f",
    "Global_X": "%.3f",
    "Global_Y": "%.3f",
    "v_length": "%.2f",
    "v_Width": "%.2f",
    "v_Vel": "%.2f",
    "v_Acc": "%.2f",
    "Space_Headway": "%.2f",
    "Time_Headway": "%.2f",
}


@dataclass(frozen=True)
class TrajectoryTable:
    """Every recorded row in SI, sorted by vehicle then frame (the CSV is derived from this)."""

    vehicle_id: IntArray
    frame: IntArray
    x_m: FloatArray
    y_m: FloatArray
    speed_mps: FloatArray
    accel_mps2: FloatArray
    direction: IntArray
    movement: IntArray
    lane_id: IntArray
    int_id: IntArray
    section_id: IntArray
    cross_street: IntArray
    along_sign: FloatArray
    preceding: IntArray
    following: IntArray
    space_headway_m: FloatArray

    def __len__(self) -> int:
        return int(self.vehicle_id.size)

    def row_of(self, vehicle_id: IntArray, frame: IntArray) -> IntArray:
        """Row index of each (vehicle, frame), -1 where the vehicle was not recorded then."""
        key = self.vehicle_id * 10_000_000 + self.frame
        want = vehicle_id * 10_000_000 + frame
        pos = np.searchsorted(key, want)
        pos = np.minimum(pos, key.size - 1)
        return np.where(key[pos] == want, pos, -1)


def read_fcd(
    fcd_csv: Path, network: CorridorNetwork, planned: list[PlannedVehicle], begin_s: float
) -> TrajectoryTable:
    """Load SUMO's fcd CSV and derive the NGSIM columns that need the network or the routes."""
    header = fcd_csv.open().readline().strip().split(";")
    try:
        cols = [
            header.index(f"vehicle_{c}") for c in ("id", "x", "y", "speed", "acceleration", "pos", "lane")
        ]
        t_col = header.index("timestep_time")
    except ValueError as exc:
        raise SimulationError(f"{fcd_csv}: unexpected fcd columns {header} ({exc})") from exc
    num = np.loadtxt(fcd_csv, delimiter=";", skiprows=1, usecols=(t_col, *cols[:6]), ndmin=2)
    lane_names = np.loadtxt(fcd_csv, delimiter=";", skiprows=1, usecols=(cols[6],), dtype=str, ndmin=1)
    if num.shape[0] == 0:
        raise SimulationError(f"{fcd_csv}: SUMO recorded no vehicle in the study area")
    frame = np.rint((num[:, 0] - begin_s) * 10.0).astype(np.int64) + 1
    vid = num[:, 1].astype(np.int64)
    order = np.lexsort((frame, vid))
    vid, frame, num, lane_names = vid[order], frame[order], num[order], lane_names[order]

    uniq, lane_code = np.unique(lane_names, return_inverse=True)
    infos = []
    for name in uniq:
        info = network.lanes.get(str(name))
        if info is None:
            raise SimulationError(f"{fcd_csv}: lane {name!r} is not in the corridor network")
        infos.append(info)

    def per_lane(attr: str) -> IntArray:
        return np.array([getattr(i, attr) for i in infos], dtype=np.int64)[lane_code]

    direction = per_lane("direction")
    int_id = per_lane("int_id")
    movement = per_lane("movement")
    along = np.array([i.along_sign for i in infos])[lane_code]

    # Movement on a normal lane: the turn the route makes at the end of this edge (or, on the
    # last edge, the one it just made).
    edge_names = [str(n).rsplit("_", 1)[0] for n in uniq]
    edge_index = {e: i for i, e in enumerate(sorted(set(edge_names)))}
    edge_code = np.array([edge_index[e] for e in edge_names], dtype=np.int64)[lane_code]
    n_edges = len(edge_index)
    lookup: dict[int, int] = {}
    for pv in planned:
        for i, edge in enumerate(pv.edges):
            if edge not in edge_index:
                continue
            if i + 1 < len(pv.edges):
                m = network.edge_movement.get((edge, pv.edges[i + 1]), int(Movement.THROUGH))
            elif i > 0:
                m = network.edge_movement.get((pv.edges[i - 1], edge), int(Movement.THROUGH))
            else:
                m = int(Movement.THROUGH)
            lookup[pv.vehicle_id * n_edges + edge_index[edge]] = m
    on_link = movement == 0
    keys = vid[on_link] * n_edges + edge_code[on_link]
    ukeys, inv = np.unique(keys, return_inverse=True)
    movement[on_link] = np.array([lookup.get(int(k), int(Movement.THROUGH)) for k in ukeys])[inv]

    x, y = num[:, 2], num[:, 3]
    lane_id = per_lane("lane_id")
    cross = per_lane("cross_street")
    # Same-lane neighbours: one ordering key per lane "string" (an arterial lane runs through
    # every box it goes straight across), longitudinal coordinate along the travel direction.
    straight_axis = (int_id == 0) | (movement == Movement.THROUGH)
    group = np.where(
        straight_axis,
        (cross * 10 + direction) * 100 + lane_id,
        1_000_000 + lane_code,
    )
    axis_y = np.isin(direction, (Direction.NB, Direction.SB))
    # turning movements inside a box are ordered by the distance driven on that internal lane
    coord = np.where(straight_axis, np.where(axis_y, y, x) * along, num[:, 6])
    preceding, following, gap = _neighbours(vid, frame, group, coord)
    return TrajectoryTable(
        vehicle_id=vid,
        frame=frame,
        x_m=x,
        y_m=y,
        speed_mps=num[:, 4],
        accel_mps2=num[:, 5],
        direction=direction,
        movement=movement,
        lane_id=lane_id,
        int_id=int_id,
        section_id=per_lane("section_id"),
        cross_street=cross,
        along_sign=along,
        preceding=preceding,
        following=following,
        space_headway_m=gap,
    )


def _neighbours(
    vid: IntArray, frame: IntArray, group: IntArray, coord: FloatArray
) -> tuple[IntArray, IntArray, FloatArray]:
    order = np.lexsort((coord, group, frame))
    same = (frame[order][1:] == frame[order][:-1]) & (group[order][1:] == group[order][:-1])
    preceding = np.zeros(vid.size, dtype=np.int64)
    following = np.zeros(vid.size, dtype=np.int64)
    gap = np.zeros(vid.size)
    behind, ahead = order[:-1][same], order[1:][same]
    preceding[behind] = vid[ahead]
    following[ahead] = vid[behind]
    gap[behind] = coord[ahead] - coord[behind]
    return preceding, following, gap


def write_trajectories(table: TrajectoryTable, planned: list[PlannedVehicle], path: Path) -> None:
    """NGSIM trajectory CSV (US units), rows sorted by Vehicle_ID then Frame_ID."""
    by_id = {pv.vehicle_id: pv for pv in planned}
    ids = np.unique(table.vehicle_id)
    length = np.array([by_id[int(i)].length_m for i in ids])
    width = np.array([by_id[int(i)].width_m for i in ids])
    vclass = np.array([by_id[int(i)].object_class for i in ids])
    o_zone = np.array([by_id[int(i)].o_zone for i in ids])
    d_zone = np.array([by_id[int(i)].d_zone for i in ids])
    idx = np.searchsorted(ids, table.vehicle_id)
    counts = np.bincount(idx)
    stopped = table.speed_mps < STOPPED_SPEED_MPS
    has_leader = table.preceding > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        thw = np.where(stopped, STOPPED_TIME_HEADWAY_S, table.space_headway_m / table.speed_mps)
    thw = np.where(has_leader, np.minimum(thw, STOPPED_TIME_HEADWAY_S), 0.0)
    local_x, local_y = table.x_m * FT_PER_M, table.y_m * FT_PER_M
    columns: dict[str, npt.NDArray[Any]] = {
        "Vehicle_ID": table.vehicle_id,
        "Frame_ID": table.frame,
        "Total_Frames": counts[idx],
        "Global_Time": T0_MS + (table.frame - 1) * FRAME_PERIOD_MS,
        "Local_X": local_x,
        "Local_Y": local_y,
        "Global_X": local_x + GLOBAL_OFFSET_FT[0],
        "Global_Y": local_y + GLOBAL_OFFSET_FT[1],
        "v_length": length[idx] * FT_PER_M,
        "v_Width": width[idx] * FT_PER_M,
        "v_Class": vclass[idx],
        "v_Vel": table.speed_mps * FT_PER_M,
        "v_Acc": table.accel_mps2 * FT_PER_M,
        "Lane_ID": table.lane_id,
        "O_Zone": o_zone[idx],
        "D_Zone": d_zone[idx],
        "Int_ID": table.int_id,
        "Section_ID": table.section_id,
        "Direction": table.direction,
        "Movement": table.movement,
        "Preceding": table.preceding,
        "Following": table.following,
        "Space_Headway": table.space_headway_m * FT_PER_M,
        "Time_Headway": thw,
    }
    matrix = np.column_stack([columns[c].astype(np.float64) for c in TRAJECTORY_COLUMNS])
    fmt = [_FORMATS.get(c, "%d") for c in TRAJECTORY_COLUMNS]
    with path.open("w", newline="\n") as fh:
        np.savetxt(fh, matrix, fmt=fmt, delimiter=",", header=",".join(TRAJECTORY_COLUMNS), comments="")


@dataclass(frozen=True)
class SignalChange:
    """One change of the signal of (intersection, direction of travel, movement)."""

    time_s: float
    intersection_id: int
    direction: int
    movement: int
    state: str


_LETTER = {"G": "G", "g": "G", "y": "Y", "Y": "Y", "r": "R", "R": "R", "s": "R", "u": "Y", "o": "G", "O": "G"}


def read_signal_changes(
    tls_xml: Path, network: CorridorNetwork, begin_s: float, end_s: float
) -> list[SignalChange]:
    """Per-movement G/Y/R changes in [begin_s, end_s], starting with the state at begin_s."""
    k_of = {node_id(k): k for k in range(1, network.layout.intersection_count + 1)}
    current: dict[tuple[int, int, int], str] = {}
    changes: list[SignalChange] = []
    started = False
    for _, elem in ET.iterparse(tls_xml):
        if elem.tag != "tlsState":
            continue
        t = float(elem.get("time", "0"))
        if t > end_s + 1e-6:
            break
        if not started and t > begin_s + 1e-6:
            changes.extend(SignalChange(begin_s, *key, state) for key, state in sorted(current.items()))
            started = True
        tls = elem.get("id", "")
        state = elem.get("state", "")
        groups: dict[tuple[int, int, int], str] = {}
        for index, (direction, movement) in network.link_groups[tls].items():
            groups.setdefault((k_of[tls], direction, movement), _LETTER[state[index]])
        for key, letter in groups.items():
            if current.get(key) != letter:
                current[key] = letter
                if started:
                    changes.append(SignalChange(t, *key, letter))
        elem.clear()
    if not started:
        changes.extend(SignalChange(begin_s, *key, state) for key, state in sorted(current.items()))
    changes.sort(key=lambda c: (c.time_s, c.intersection_id, c.direction, c.movement))
    return changes


def write_signals(changes: list[SignalChange], begin_s: float, path: Path) -> None:
    """signals.csv: Global_Time,Int_ID,Direction,Movement,State."""
    lines = [",".join(SIGNAL_COLUMNS)]
    for c in changes:
        ms = T0_MS + round((c.time_s - begin_s) * 1000.0)
        lines.append(f"{ms},{c.intersection_id},{c.direction},{c.movement},{c.state}")
    path.write_text("\n".join(lines) + "\n")


def map_document(network: CorridorNetwork) -> dict[str, Any]:
    """map.yaml contents: one through approach per (intersection, direction), stop bars in feet."""
    layout = network.layout
    by_k: dict[int, list[dict[str, Any]]] = {}
    for bar in network.stop_bars:
        arterial = bar.direction in (Direction.NB, Direction.SB)
        by_k.setdefault(bar.intersection_id, []).append(
            {
                "direction": bar.direction,
                "movement": int(Movement.THROUGH),
                "stop_bar": [
                    [round(bar.left_xy[0] * FT_PER_M, 2), round(bar.left_xy[1] * FT_PER_M, 2)],
                    [round(bar.right_xy[0] * FT_PER_M, 2), round(bar.right_xy[1] * FT_PER_M, 2)],
                ],
                "speed_limit_mph": layout.speed_limit_mph if arterial else layout.cross_speed_limit_mph,
                "lanes": bar.lanes,
                "lane_width_ft": round(layout.lane_width_m * FT_PER_M, 2),
                "upstream_length_ft": round(bar.approach_length_m * FT_PER_M, 1),
            }
        )
    return {
        "units": "feet",
        "speed_limit_mph": layout.speed_limit_mph,
        "frame": "local",
        "intersections": [{"id": k, "approaches": by_k[k]} for k in sorted(by_k)],
    }


def write_map(document: dict[str, Any], path: Path) -> None:
    path.write_text(yaml.safe_dump(document, sort_keys=False, default_flow_style=None))
