"""An offline-planner episode drawn on the course's overhead map: the body's path, one dot per
decision (numbered every fifth), for the failure cases in docs/offline-planner.md.

    .venv/bin/python -m tests.offline.picture tests/sim/data/generated/gen1-outdoor-26.toml \\
        --seed 0 -o docs/img/offline-failure.png
"""

from __future__ import annotations

import argparse
import asyncio
import itertools
from pathlib import Path

import cv2
import numpy as np

from robot_driver.sim import SimRobot
from tests.offline.closed_loop import run_episode


async def draw(course: str, seed: int, output: Path) -> str:
    episode = await run_episode(course, seed)
    async with SimRobot(course, seed=seed) as robot:
        image = np.ascontiguousarray(await robot.map_image(with_robot=False))
        _, renderer = robot._require()  # the map's projection (a test tool may reach in)
        points = [renderer.world_to_map(x, y) for x, y, _ in episode.poses]
    for a, b in itertools.pairwise(points):
        cv2.line(image, a, b, (230, 40, 200), 2, cv2.LINE_AA)
    for i, point in enumerate(points):
        cv2.circle(image, point, 3, (40, 40, 230), -1, cv2.LINE_AA)
        if i % 5 == 0:
            cv2.putText(image, str(i), (point[0] + 4, point[1] - 4), 0, 0.4, (0, 0, 0), 1)
    verdict = "reached the toy" if episode.success else "did not reach the toy"
    cv2.putText(
        image, f"{Path(course).stem} seed {seed}: {verdict}", (8, 16), 0, 0.45, (0, 0, 0), 1
    )
    output.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(output), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    return " ".join(f"{s.value[:2]}{m.value[0]}" for s, m, _ in episode.steps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("course")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("-o", "--output", type=Path, required=True)
    args = parser.parse_args()
    print(asyncio.run(draw(args.course, args.seed, args.output)))


if __name__ == "__main__":
    main()
