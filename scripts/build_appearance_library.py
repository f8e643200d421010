"""Build the appearance library: real zebras and giraffes cut out of ../shared/data (see sim/world/cutouts.py).

The library lives outside the repository, in $WILDLIVE_CACHE/appearance or
~/.cache/wildlive/appearance; the renderer builds it itself the first time it
needs it, so running this script only does that work ahead of time.

    .venv/bin/python scripts/build_appearance_library.py          # build if absent or stale
    .venv/bin/python scripts/build_appearance_library.py --force  # build again
"""

from __future__ import annotations

import argparse
import collections
import sys

from sim.world import appearance, cutouts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--force", action="store_true", help="build again even if the cached library is current")
    args = parser.parse_args()
    problem = cutouts.missing_sources(appearance.shared_data_dir())
    if problem:
        print(f"build_appearance_library: {problem}", file=sys.stderr)
        return 2
    library = appearance.ensure_library(progress=sys.stderr, rebuild=args.force)
    counts = collections.Counter(cycle.species for cycle in library.cycles)
    frames = collections.Counter()
    for cycle in library.cycles:
        frames[cycle.species] += len(cycle.frames)
    print(f"appearance library in {appearance.cache_dir()}:")
    for species in sorted(counts):
        print(f"  {species}: {counts[species]} cycles, {frames[species]} cut-outs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
