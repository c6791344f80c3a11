"""Who drives on the corridor: vehicle classes, driver classes and Poisson demand.

Every vehicle gets its own SUMO ``vType`` whose parameters are drawn from its vehicle class
(motorcycle / car / truck: size, acceleration, braking) and its driver class (cautious /
normal / aggressive: desired speed, comfortable deceleration, headway, imperfection and
yellow-light behaviour). SUMO decides stop-or-go at yellow from these: a driver stops if it
can brake before the line at ``decel`` (floored by ``--tls.yellow.min-decel``) unless it is
still within its ``jmDriveAfterYellowTime`` of the onset; a driver with a non-negative
``jmDriveAfterRedTime`` always goes on yellow and may enter up to that long after red.
All randomness comes from one numpy generator seeded by the run's seed, so a seed fixes the
demand; SUMO's own ``--seed`` fixes the driving imperfection.

Red-light running (issue 15; labelled by ``core.episodes.red_light_encounters``): with the
default populations the corridor produces 1.9 entries on red per approach-hour (15 in the
30-minute seed-4 run, 16 through approaches; 26 in seed 21's), 5.3 per 1000 vehicles facing a
yellow or red, median 0.8 s into the red. Field figure used: Bonneson (2003), "Stop! Running
that red light could be deadly!", Texas Transportation Researcher 39(2), p. 10 (TTI project
0-4196, urban Texas intersection approaches): violations "about every 25 minutes" on average
(2.4 per hour) and "as often as every six minutes" (10 per hour) at the busiest; Hunter's Rhode
Island study (20 intersections, 1,359 h observed) found 6.3 per intersection-hour (1.2-15.0),
against 7.5 here for four approaches. The defaults are therefore left as they are. No field
figure per 1000 vehicles facing a yellow or red could be verified.
"""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from yieldpred_ros.core.types import ObjectClass
from yieldpred_ros.sumo.network import CorridorLayout, node_id

Range = tuple[float, float]


@dataclass(frozen=True)
class DriverClass:
    """A population of drivers; each value is sampled uniformly from its range per vehicle."""

    name: str
    """Label written into the vType id (for analysis, not used by SUMO)."""
    share: float
    """Fraction of drivers of this class."""
    speed_factor_mean: float
    """Mean desired speed as a multiple of the limit."""
    speed_factor_sd: float
    """Standard deviation of the desired-speed factor (normal, clipped to 0.75-1.3)."""
    accel_scale: Range
    """Multiplier on the vehicle class's acceleration."""
    decel_mps2: Range
    """Comfortable deceleration: SUMO stops for yellow if it can brake at this rate [m/s^2]."""
    tau_s: Range
    """Desired time headway (Krauss tau) [s]."""
    sigma: Range
    """Driver imperfection (Krauss sigma, 0..1)."""
    drive_after_yellow_s: Range
    """jmDriveAfterYellowTime: ignore the yellow for this long after onset [s]."""
    red_runner_share: float = 0.0
    """Fraction of this class that always goes on yellow and may enter just after red."""
    drive_after_red_s: Range = (0.0, 0.0)
    """jmDriveAfterRedTime of the red runners [s]."""


@dataclass(frozen=True)
class VehicleClass:
    """A vehicle class and its physical spread."""

    object_class: int
    """NGSIM v_Class: 1 motorcycle, 2 auto, 3 truck."""
    share: float
    """Fraction of vehicles."""
    length_m: Range
    """Length [m]."""
    width_m: Range
    """Width [m]."""
    accel_mps2: Range
    """Maximum acceleration before the driver's scaling [m/s^2]."""
    decel_cap_mps2: float
    """Upper bound on the comfortable deceleration (trucks brake gently) [m/s^2]."""
    emergency_decel_mps2: float
    """Physical braking limit [m/s^2]."""
    max_speed_mps: float
    """Vehicle top speed [m/s]."""
    vclass: str
    """SUMO vClass."""
    min_gap_m: Range = (1.5, 3.0)
    """Standstill gap to the leader [m]."""


def _default_drivers() -> tuple[DriverClass, ...]:
    return (
        DriverClass(
            name="cautious",
            share=0.30,
            speed_factor_mean=0.95,
            speed_factor_sd=0.07,
            accel_scale=(0.75, 0.95),
            decel_mps2=(3.4, 4.6),
            tau_s=(1.3, 1.9),
            sigma=(0.3, 0.5),
            drive_after_yellow_s=(0.0, 0.0),
        ),
        DriverClass(
            name="normal",
            share=0.50,
            speed_factor_mean=1.02,
            speed_factor_sd=0.08,
            accel_scale=(0.9, 1.1),
            decel_mps2=(2.7, 3.9),
            tau_s=(1.0, 1.4),
            sigma=(0.4, 0.6),
            drive_after_yellow_s=(0.0, 1.2),
        ),
        DriverClass(
            name="aggressive",
            share=0.20,
            speed_factor_mean=1.10,
            speed_factor_sd=0.08,
            accel_scale=(1.05, 1.3),
            decel_mps2=(2.5, 3.3),
            tau_s=(0.7, 1.1),
            sigma=(0.5, 0.7),
            drive_after_yellow_s=(0.8, 2.2),
            red_runner_share=0.5,
            drive_after_red_s=(0.2, 1.0),
        ),
    )


def _default_vehicles() -> tuple[VehicleClass, ...]:
    return (
        VehicleClass(
            object_class=ObjectClass.MOTORCYCLE,
            share=0.02,
            length_m=(2.0, 2.4),
            width_m=(0.8, 1.0),
            accel_mps2=(3.2, 4.0),
            decel_cap_mps2=5.0,
            emergency_decel_mps2=8.0,
            max_speed_mps=45.0,
            vclass="motorcycle",
            min_gap_m=(1.0, 2.0),
        ),
        VehicleClass(
            object_class=ObjectClass.CAR,
            share=0.93,
            length_m=(4.0, 5.4),
            width_m=(1.7, 2.0),
            accel_mps2=(2.2, 3.0),
            decel_cap_mps2=5.0,
            emergency_decel_mps2=9.0,
            max_speed_mps=50.0,
            vclass="passenger",
        ),
        VehicleClass(
            object_class=ObjectClass.TRUCK,
            share=0.05,
            length_m=(8.0, 14.0),
            width_m=(2.4, 2.6),
            accel_mps2=(1.0, 1.5),
            decel_cap_mps2=3.2,
            emergency_decel_mps2=7.0,
            max_speed_mps=30.0,
            vclass="truck",
            min_gap_m=(2.0, 3.5),
        ),
    )


@dataclass(frozen=True)
class DemandConfig:
    """Traffic volumes, turning shares and the driver/vehicle populations."""

    arterial_vph: float = 1250.0
    """Arrivals per hour per direction at each end of the arterial."""
    cross_vph: tuple[float, ...] = (250.0, 350.0, 200.0, 250.0)
    """Arrivals per hour per direction on each cross street, south to north."""
    arterial_left_share: float = 0.03
    """Probability that an arterial vehicle turns left at a given intersection."""
    arterial_right_share: float = 0.04
    """Probability that an arterial vehicle turns right at a given intersection."""
    cross_turn_share: float = 0.15
    """Probability that a cross-street vehicle turns onto the arterial (each way)."""
    drivers: tuple[DriverClass, ...] = field(default_factory=_default_drivers)
    """Driver populations."""
    vehicles: tuple[VehicleClass, ...] = field(default_factory=_default_vehicles)
    """Vehicle populations."""


@dataclass(frozen=True)
class PlannedVehicle:
    """One vehicle as generated (before SUMO drives it)."""

    vehicle_id: int
    depart_s: float
    edges: tuple[str, ...]
    object_class: int
    length_m: float
    width_m: float
    driver: str
    o_zone: int
    d_zone: int


#: Zone numbering written to O_Zone/D_Zone: 1 south end, 2 north end of the arterial,
#: 10*k+1 west and 10*k+2 east end of intersection k's cross street.
def zone_of_node(node: str) -> int:
    """Zone id of a boundary node (``S``, ``N``, ``Wk``, ``Ek``)."""
    if node == "S":
        return 1
    if node == "N":
        return 2
    k = int(node[1:])
    return 10 * k + (1 if node[0] == "W" else 2)


def plan_demand(
    layout: CorridorLayout, config: DemandConfig, begin_s: float, end_s: float, rng: np.random.Generator
) -> list[PlannedVehicle]:
    """Poisson arrivals on every entry; routes and per-vehicle parameters drawn from ``rng``."""
    n = layout.intersection_count
    chain = ["S", *[node_id(k) for k in range(1, n + 1)], "N"]
    trips: list[tuple[float, list[str]]] = []  # (depart, node sequence)

    def arrivals(vph: float) -> np.ndarray:
        count = rng.poisson(vph * (end_s - begin_s) / 3600.0)
        return np.sort(rng.uniform(begin_s, end_s, size=count))

    for seq in (chain, chain[::-1]):
        for t in arrivals(config.arterial_vph):
            nodes = [seq[0]]
            for node in seq[1:-1]:
                nodes.append(node)
                u = rng.uniform()
                if u < config.arterial_left_share + config.arterial_right_share:
                    left = u < config.arterial_left_share
                    k = int(node[1:])
                    heading_north = seq[0] == "S"
                    # left of a northbound driver is west
                    west = left == heading_north
                    nodes.append(f"W{k}" if west else f"E{k}")
                    break
            else:
                nodes.append(seq[-1])
            trips.append((float(t), nodes))
    for k in range(1, n + 1):
        i = node_id(k)
        for start, end in ((f"W{k}", f"E{k}"), (f"E{k}", f"W{k}")):
            for t in arrivals(config.cross_vph[k - 1]):
                u = rng.uniform()
                if u < 2 * config.cross_turn_share:
                    eastbound = start.startswith("W")
                    go_north = (u < config.cross_turn_share) == eastbound  # left of EB is north
                    tail = chain[k + 1 :] if go_north else chain[:k][::-1]
                    nodes = [start, i, *tail]
                else:
                    nodes = [start, i, end]
                trips.append((float(t), nodes))
    trips.sort(key=lambda trip: (trip[0], trip[1][0]))

    veh_shares = np.array([v.share for v in config.vehicles])
    drv_shares = np.array([d.share for d in config.drivers])
    planned = []
    for vid, (t, nodes) in enumerate(trips, start=1):
        vc = config.vehicles[int(rng.choice(len(veh_shares), p=veh_shares / veh_shares.sum()))]
        dc = config.drivers[int(rng.choice(len(drv_shares), p=drv_shares / drv_shares.sum()))]
        planned.append(
            PlannedVehicle(
                vehicle_id=vid,
                depart_s=round(t, 1),
                edges=tuple(f"{a}{b}" for a, b in itertools.pairwise(nodes)),
                object_class=int(vc.object_class),
                length_m=round(float(rng.uniform(*vc.length_m)), 2),
                width_m=round(float(rng.uniform(*vc.width_m)), 2),
                driver=f"{dc.name}:{vc.vclass}",
                o_zone=zone_of_node(nodes[0]),
                d_zone=zone_of_node(nodes[-1]),
            )
        )
    return planned


DRIVER_COLUMNS = (
    "Vehicle_ID", "driver_class", "vehicle_class", "red_runner", "drive_after_red_s",
    "drive_after_yellow_s", "speed_factor", "accel_mps2", "decel_mps2", "emergency_decel_mps2",
    "tau_s", "sigma",
)  # fmt: skip
"""Columns of ``drivers.csv``: what SUMO was told about each driver, which no tracker sees."""


def write_routes(
    planned: list[PlannedVehicle], config: DemandConfig, rng: np.random.Generator, path: Path
) -> list[dict[str, str]]:
    """One vType per vehicle (parameters sampled now) and the vehicles in departure order.
    Returns each vehicle's sampled driver as a ``DRIVER_COLUMNS`` row (``write_drivers``)."""
    drivers = {d.name: d for d in config.drivers}
    vehicles = {v.vclass: v for v in config.vehicles}
    root = ET.Element("routes")
    rows: list[dict[str, str]] = []
    for pv in planned:
        dname, vname = pv.driver.split(":")
        dc, vc = drivers[dname], vehicles[vname]
        speed_factor = float(np.clip(rng.normal(dc.speed_factor_mean, dc.speed_factor_sd), 0.75, 1.3))
        decel = min(float(rng.uniform(*dc.decel_mps2)), vc.decel_cap_mps2)
        attrib = {
            "id": f"t{pv.vehicle_id}_{dname}",
            "vClass": vc.vclass,
            "length": f"{pv.length_m:.2f}",
            "width": f"{pv.width_m:.2f}",
            "minGap": f"{rng.uniform(*vc.min_gap_m):.2f}",
            "accel": f"{rng.uniform(*vc.accel_mps2) * rng.uniform(*dc.accel_scale):.2f}",
            "decel": f"{decel:.2f}",
            "emergencyDecel": f"{vc.emergency_decel_mps2:.1f}",
            "tau": f"{rng.uniform(*dc.tau_s):.2f}",
            "sigma": f"{rng.uniform(*dc.sigma):.2f}",
            "speedFactor": f"{speed_factor:.3f}",
            "speedDev": "0",
            "maxSpeed": f"{vc.max_speed_mps:.1f}",
            "jmDriveAfterYellowTime": f"{rng.uniform(*dc.drive_after_yellow_s):.2f}",
        }
        if rng.uniform() < dc.red_runner_share:
            attrib["jmDriveAfterRedTime"] = f"{rng.uniform(*dc.drive_after_red_s):.2f}"
        ET.SubElement(root, "vType", attrib=attrib)
        rows.append(
            {
                "Vehicle_ID": str(pv.vehicle_id),
                "driver_class": dname,
                "vehicle_class": vname,
                "red_runner": "1" if "jmDriveAfterRedTime" in attrib else "0",
                "drive_after_red_s": attrib.get("jmDriveAfterRedTime", ""),
                "drive_after_yellow_s": attrib["jmDriveAfterYellowTime"],
                "speed_factor": attrib["speedFactor"],
                "accel_mps2": attrib["accel"],
                "decel_mps2": attrib["decel"],
                "emergency_decel_mps2": attrib["emergencyDecel"],
                "tau_s": attrib["tau"],
                "sigma": attrib["sigma"],
            }
        )
        veh = ET.SubElement(
            root,
            "vehicle",
            id=str(pv.vehicle_id),
            type=attrib["id"],
            depart=f"{pv.depart_s:.1f}",
            departLane="best",
            departSpeed="max",
            departPos="base",
        )
        ET.SubElement(veh, "route", edges=" ".join(pv.edges))
    ET.ElementTree(root).write(path, encoding="unicode")
    return rows


def write_drivers(rows: list[dict[str, str]], path: Path) -> None:
    """``drivers.csv``: the simulator's hidden per-driver attributes (class, red runner or not,
    SUMO parameters), keyed by the simulated vehicle id, for analysis only (``convert`` does not
    read it; with tracker noise the ids are those of ``trajectories_truth.csv``)."""
    import csv

    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(DRIVER_COLUMNS))
        w.writeheader()
        w.writerows(rows)
