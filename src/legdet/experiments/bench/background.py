"""Background labels against the hand labels of the leg_tracker bags (``legdet bench background``).

The positive leg_tracker bags were recorded by a standing scanner while people walked past; their
``/leg_cluster_positions`` list the hand-labelled legs. :func:`score_bag` labels a bag from its
background (:func:`legdet.learn.background.background_labels`) and compares those labels with
the hand labels of the same segments (:func:`legdet.learn.positions.label_by_positions`):
precision of the background's legs, recall of the hand-labelled legs, and how many of its
negatives are hand-labelled legs. The hand labels are incomplete (they mark legs only, in the
area where people were asked to walk, often one leg of a person), so a background leg that they
do not mark is not always wrong. :func:`score_simulated` therefore also labels simulated rooms
seen by a standing scanner, whose every segment's answer is known
(:func:`legdet.sim.labels.labelled_features`). Run it with ``legdet bench background``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from legdet.config import Config
from legdet.experiments.bench.people import robot_drives
from legdet.learn.background import BackgroundAgreement, agreement, background_labels
from legdet.learn.positions import label_by_positions, read_positions
from legdet.pipeline import extract_features
from legdet.sim.labels import labelled_features
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

__all__ = [
    "POSITIVE_BAGS",
    "SIM_FIRST_SEED",
    "SIM_ROOMS",
    "SIM_SCANS",
    "SIM_SENSOR",
    "background_markdown",
    "score_bag",
    "score_folder",
    "score_simulated",
    "simulated_markdown",
]

POSITIVE_BAGS = tuple(f"positive_{i}_extracted.bag" for i in (1, 2, 3, 4, 6, 7))
"""The leg_tracker bags with hand-labelled legs (``/training_scan``, ``/leg_cluster_positions``)."""


SIM_ROOMS = 8
"""Simulated rooms with a standing scanner that ``legdet bench background`` labels by default."""

SIM_SCANS = 300
"""Scans of each simulated room: 40 s at the leg_tracker scanner's 7.5 Hz."""

SIM_FIRST_SEED = 3000
"""First seed of the simulated random rooms (the shipped models train on none of 3000 on)."""

SIM_SENSOR = "leg_tracker"
"""Scanner of the simulated rooms: the leg_tracker bags' (768 beams, 270 degrees)."""


AREA_MARGIN_M = 0.25
"""The labelled area of a bag: the box around all its hand-labelled positions, widened by this."""


def score_bag(
    bag: Path,
    config: Config,
    scan_topic: str = "/training_scan",
    positions_topic: str = "/leg_cluster_positions",
) -> tuple[BackgroundAgreement, BackgroundAgreement]:
    """Label a bag from its background and count its agreement with the hand labels.

    The hand labels cover only the area where people were asked to walk; people walking
    elsewhere in view are not labelled. The second count is therefore taken over the segments
    inside the labelled area (the box around every hand-labelled position of the bag, widened by
    :data:`AREA_MARGIN_M`).

    Args:
        bag: A bag with a LaserScan topic and a topic of hand-labelled leg positions.
        config: Segmentation, feature and background settings.
        scan_topic: The LaserScan topic.
        positions_topic: The topic of the hand-labelled leg positions.

    Returns:
        The counts over all segments, and over the segments inside the labelled area.
    """
    scans, positions = read_positions(bag, scan_topic, positions_topic)
    name = f"{bag.name}:{scan_topic}"
    background = background_labels(scans, config, source="bag", recording=name)
    _, table = extract_features(scans, config, source="bag", recording=name)
    hand = label_by_positions(table, positions)
    every = np.concatenate(positions)
    low, high = every.min(axis=0) - AREA_MARGIN_M, every.max(axis=0) + AREA_MARGIN_M
    inside = (table.x >= low[0]) & (table.x <= high[0]) & (table.y >= low[1]) & (table.y <= high[1])
    return agreement(background, hand), agreement(background.select(inside), hand.select(inside))


def score_folder(
    folder: Path, config: Config
) -> dict[str, tuple[BackgroundAgreement, BackgroundAgreement]]:
    """Score every positive leg_tracker bag of a folder, by bag name (see :func:`score_bag`)."""
    return {name: score_bag(folder / name, config) for name in POSITIVE_BAGS}


def score_simulated(
    config: Config,
    rooms: int = SIM_ROOMS,
    n_scans: int = SIM_SCANS,
    first_seed: int = SIM_FIRST_SEED,
    sensor_name: str = SIM_SENSOR,
) -> dict[str, BackgroundAgreement]:
    """Label simulated rooms of a standing scanner by their background; count against the truth.

    The random rooms (furniture, clutter, people standing and walking) are taken seed by seed
    from ``first_seed``, keeping those whose robot stands (half of them; at most ``4 * rooms``
    seeds are tried). Every segment's true label is known, so a background leg that is not a
    true leg is wrong, and a negative that is a true leg is a person standing still for the
    whole recording (part of the background, as on a real recording).

    Args:
        config: Segmentation, feature and background settings.
        rooms: Rooms to label.
        n_scans: Scans per room.
        first_seed: Seed of the first room tried.
        sensor_name: Scanner preset.

    Returns:
        Room name (``random:SEED``) -> agreement with the truth (its "hand" counts: true legs).
    """
    out: dict[str, BackgroundAgreement] = {}
    for seed in range(first_seed, first_seed + 4 * rooms):
        if len(out) == rooms:
            break
        recording = simulate(make_scenario("random", seed, n_scans, sensor_name), config.sim)
        if robot_drives(recording):
            continue
        name = f"random:{seed}"
        found = background_labels(recording.scans(), config, source="sim", recording=name)
        out[name] = agreement(found, labelled_features(recording, config))
    return out


def simulated_markdown(scores: dict[str, BackgroundAgreement], n_scans: int = SIM_SCANS) -> str:
    """Render :func:`score_simulated`'s scores: a row per room and one for all.

    Args:
        scores: Room name -> agreement with the simulator's truth.
        n_scans: Scans per room (for the caption).

    Returns:
        A Markdown table with a caption.
    """
    lines = [
        f"\nsimulated rooms of a standing scanner ({SIM_SENSOR}, {n_scans} scans each; every "
        "segment's answer known):\n",
        "| room | segments | legs | true legs among them | precision | true legs | recall "
        "| negatives | true legs among them | unknown |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        *(_row(name, a) for name, a in scores.items()),
        _row("**all**", _total(list(scores.values()))),
    ]
    return "\n".join(lines) + "\n"


def _row(name: str, a: BackgroundAgreement) -> str:
    return (
        f"| {name} | {a.n_rows} | {a.legs} | {a.legs_correct} | {a.precision:.3f} | "
        f"{a.hand_legs} | {a.recall:.3f} | {a.negatives} | {a.negatives_hand_legs} | "
        f"{a.unknown} |"
    )


def _total(scores: list[BackgroundAgreement]) -> BackgroundAgreement:
    keys = ("n_rows", "legs", "legs_correct", "negatives", "negatives_hand_legs", "hand_legs")
    return BackgroundAgreement(**{key: sum(getattr(a, key) for a in scores) for key in keys})


def background_markdown(scores: dict[str, tuple[BackgroundAgreement, BackgroundAgreement]]) -> str:
    """Render :func:`score_folder`'s scores: all segments, then inside the labelled area.

    Args:
        scores: Bag name -> (agreement over all segments, inside the labelled area).

    Returns:
        Two Markdown tables, a row per bag and one for all.
    """
    lines = []
    for title, which in (("all segments", 0), ("inside the labelled area", 1)):
        lines += [
            f"\n{title}:\n",
            "| bag | segments | legs | hand legs among them | precision | hand legs | recall "
            "| negatives | hand legs among them | unknown |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
            *(_row(name, pair[which]) for name, pair in scores.items()),
            _row("**all**", _total([pair[which] for pair in scores.values()])),
        ]
    return "\n".join(lines) + "\n"
