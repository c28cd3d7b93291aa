#!/usr/bin/env python3
"""Writes assets/reasoning/household-votes.json, the embedded reasoner's household prior.

It keeps, from Housekeep's human annotations (../shared/datasets/housekeep-dev.json, the train
and validation objects; MIT licence), the number of annotators of ten who called each
receptacle of each room the right place for each object. See docs/reasoning.md.

    python3 scripts/make-household-prior.py [SOURCE] [OUT]
"""

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    source = (
        Path(sys.argv[1])
        if len(sys.argv) > 1
        else ROOT.parent / "shared/datasets/housekeep-dev.json"
    )
    out = Path(sys.argv[2]) if len(sys.argv) > 2 else ROOT / "assets/reasoning/household-votes.json"
    data = json.loads(source.read_text(encoding="utf-8"))
    table = {
        "source": data["source"],
        "derived": "correct votes only, from housekeep-dev.json by scripts/make-household-prior.py",
        "annotators": 10,
        "objects": [
            {
                "object": o["object"],
                "rooms": {
                    room: {v["receptacle"]: v["correct"] for v in votes}
                    for room, votes in sorted(o["rooms"].items())
                },
            }
            for o in data["objects"]
        ],
    }
    tmp = out.with_suffix(".json.part")
    tmp.write_text(
        json.dumps(table, separators=(",", ":"), sort_keys=True) + "\n", encoding="utf-8"
    )
    tmp.replace(out)
    print(f"wrote {out} ({len(table['objects'])} objects)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
