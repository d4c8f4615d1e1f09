"""``shadelab plan``: which light-transport effects a scene can show, what is dropped and why.

Prints one row per effect (needed or not, the decision, a one-line reason) and, unless
``--no-pilot``, what the reductions save, measured by short pilot renders of the full and
the planned configuration. ``--write-golden DIR`` writes the plan of every shipped scene
to DIR/<name>.json (the test suite keeps its golden plans in tests/golden/plans and checks
them: ``shadelab plan --write-golden tests/golden/plans`` refreshes them).
"""
from __future__ import annotations

import json
import os

from .. import planner, scenes
from ..errors import ShadelabError
from .options import activate, add_plan_arguments, add_scene_arguments, parse_defines

NAME = "plan"
HELP = "show which effects a scene needs, what the render drops and what that saves"


def add_arguments(parser) -> None:
    add_scene_arguments(parser)
    add_plan_arguments(parser)
    parser.add_argument("--no-pilot", action="store_true", help="skip the pilot renders (decisions only)")
    parser.add_argument("--json", action="store_true", help="print the plan as JSON (effect -> decision)")
    parser.add_argument("--write-golden", metavar="DIR",
                        help="write the plan of every shipped scene to DIR/<name>.json "
                             "(effect -> decision; the tests keep theirs in tests/golden/plans)")


def golden_plan(path: str) -> dict:
    """effect -> decision for a scene file, planned in the default variant."""
    return planner.plan_scene(path).plan.golden()


def write_goldens(folder: str) -> list[str]:
    os.makedirs(folder, exist_ok=True)
    written = []
    for info in scenes.list_scenes():
        target = os.path.join(folder, info.name + ".json")
        with open(target, "w", encoding="utf-8") as f:
            json.dump(golden_plan(info.path), f, indent=2)
            f.write("\n")
        written.append(target)
    return written


def run(args) -> int:
    activate(args)
    if args.write_golden:
        if args.defines:
            raise ShadelabError("--write-golden plans the shipped scenes with their defaults; drop -D")
        for path in write_goldens(args.write_golden):
            print(path)
        return 0
    planned = planner.plan_scene(args.scene, parse_defines(args.defines), args.variant,
                                 upgrade=not args.no_upgrade)
    if args.json:
        print(json.dumps(planned.plan.golden(), indent=2))
        return 0
    costs = None if args.no_pilot else planner.pilot_cost(planned)
    upgrade = None if args.no_pilot else planner.upgrade_cost(planned)
    print(f"plan for {planned.source.path}")
    print(planner.format_table(planned.plan, costs, upgrade))
    return 0
