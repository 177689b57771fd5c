"""Rendering time of `quadswarm export --format mp4|gif` for 10 s of video of a 5-agent run.

Simulates paper-000-feasibility (a leader and 4 followers, 20 s), then renders the default
video (10 s at 30 fps = 300 frames, 960x720, time-compressed 2x) to mp4 and to gif, and
prints one line per format (``--json``: one JSON object per line) with the wall-clock time
of the export (best of ``--repeat``), the frames and the frames per second.  Target: under
30 s for the mp4.

Never used as a test: absolute times depend on the machine.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from quadswarm.io.exports import export
from quadswarm.scenarios import build_run_set, load_scenario
from quadswarm.sim.runner import simulate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--formats", nargs="+", default=["mp4", "gif"], choices=["mp4", "gif"])
    ap.add_argument("--size", default="960x720")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    ds = simulate(build_run_set(load_scenario("paper-000-feasibility")))
    with tempfile.TemporaryDirectory() as tmp:
        for fmt in args.formats:
            best = float("inf")
            for _ in range(args.repeat):
                out = Path(tmp) / f"run.{fmt}"
                t0 = time.perf_counter()
                res = export(ds, fmt, out, seconds=10.0, fps=30.0, size=args.size, progress=False)
                best = min(best, time.perf_counter() - t0)
            frames = int(res.notes[0].split()[0])
            row = {"format": fmt, "agents": int(ds.sizes["agent"]), "frames": frames, "size": args.size,
                   "seconds": round(best, 2), "frames_per_second": round(frames / best, 1),
                   "file_kB": round(out.stat().st_size / 1024)}
            if args.json:
                print(json.dumps(row))
            else:
                print(f"{fmt}: {frames} frames of {args.size} ({row['agents']} agents) in {best:.1f} s "
                      f"({row['frames_per_second']:.0f} frames/s), {row['file_kB']} kB")


if __name__ == "__main__":
    main()
