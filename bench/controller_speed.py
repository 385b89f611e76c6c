"""The unpaced SITL's speed with each depth controller: `uvsitl run --speedup max`'s loop in-process with no link
(sitl_speed's idle run), armed in GUIDED, diving 12 m then holding, with controller.kind smc and ardusub
(ArduSub's depth controller), each with its quiet ticks flown as compiled spans, in the same run, rounds
interleaved, best of each. Reported, no target: what flying ArduSub's controller costs a run or a fleet vehicle,
as the SMC's real-time factor over its.
"""

from __future__ import annotations

import json
import sys
import time

from bench.baseline import REPO, run_python
from bench.common import Figure, Result, print_figures
from bench.sitl_speed import ARM_AND_DIVE

ROUNDS = 2
SIMULATED_S = 300.0
KINDS = ("smc", "ardusub")
LOADED = "config = load_config()"   # sitl_speed's run loads the shipped defaults: here with the controller's kind
assert LOADED in ARM_AND_DIVE
RUN = ARM_AND_DIVE.replace(LOADED, "config = load_config(None, ['controller.kind={kind}'])") + """
import json, time
began = time.process_time()
assert sitl.run() == 0
cpu_s = time.process_time() - began
print(json.dumps({{"rtf": sitl.figures()["real_time_factor"], "cpu_s": cpu_s, "simulated_s": sitl.now_us / 1e6,
                  "depth_m": sitl.z_m, "armed": sitl.autopilot.state.armed}}))
"""


def run() -> Result:
    began = time.perf_counter()
    runs: dict[str, list[dict]] = {kind: [] for kind in KINDS}
    for _ in range(ROUNDS):
        for kind in KINDS:
            runs[kind].append(json.loads(run_python(sys.executable, RUN.format(duration=SIMULATED_S, kind=kind),
                                                    REPO)))
    best = {kind: max(r, key=lambda x: x["rtf"]) for kind, r in runs.items()}
    smc, psc = best["smc"], best["ardusub"]
    cpu_ms = {kind: b["cpu_s"] / b["simulated_s"] * 1e3 for kind, b in best.items()}
    figures = [
        Figure("ArduSub's controller: real-time factor (armed, 12 m dive then hold, no link)", psc["rtf"], "x",
               f"SMC: {smc['rtf']:.0f}x", "report", None),
        Figure("SMC's real-time factor / ArduSub's controller's", smc["rtf"] / psc["rtf"], "x",
               f"SMC: {smc['rtf']:.0f}x", "report", None),
        Figure("ArduSub's controller: CPU per simulated second", cpu_ms["ardusub"], "ms",
               f"SMC: {cpu_ms['smc']:.2f} ms", "report", None),
    ]
    notes = [f"{kind}: the vehicle ended disarmed or away from 12 m ({b['depth_m']:.2f} m)"
             for kind, b in best.items() if not b["armed"] or abs(b["depth_m"] - 12.0) > 0.1]
    details = {"rounds": ROUNDS, "simulated_s": SIMULATED_S, "best": best, "runs": runs}
    return Result("controller_speed", figures, details, notes, time.perf_counter() - began)


if __name__ == "__main__":
    result = run()
    print_figures(result)
    print(f"  written to {result.write()}")
