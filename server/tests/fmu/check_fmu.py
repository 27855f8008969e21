"""fmpy against `slosh simulate`: validates an FMU, simulates it with nothing connected (inputs
held at zero) at the scenario's output interval, and compares every output with the result
document's, each within 1e-6 of its peak. Then sets parameters and inputs and checks they act.
Usage: check_fmu.py LANDER.fmu RESULT.json; prints the worst ratio; exit 1 on a failure."""

import json
import sys

import numpy as np
import fmpy
from fmpy.validation import validate_fmu

fmu, result_path = sys.argv[1], sys.argv[2]
problems = validate_fmu(fmu)
assert not problems, problems
md = fmpy.read_model_description(fmu)
assert md.fmiVersion == "2.0" and md.coSimulation is not None
result = json.load(open(result_path))
outputs = [v.name for v in md.modelVariables if v.causality == "output"]
dt = float(md.defaultExperiment.stepSize)
stop = float(md.defaultExperiment.stopTime)
sim = fmpy.simulate_fmu(fmu, start_time=0.0, stop_time=stop, output_interval=dt, step_size=dt,
                        fmi_type="CoSimulation", output=outputs)
assert len(sim) == len(result["t"]), (len(sim), len(result["t"]))
np.testing.assert_allclose(sim["time"], result["t"], atol=1e-9)


def reference(name):
    # `rates[1]` → result["rates"][:, 1]; `slosh[0].force[2]` → result["slosh"][0]["force"][:, 2]
    base, index = name[:-1].rsplit("[", 1)
    if base.startswith("slosh["):
        j, field = base[len("slosh["):].split("].")
        rows = result["slosh"][int(j)][field]
    else:
        rows = result[base]
    return np.array(rows)[:, int(index)]


worst = 0.0
for name in outputs:
    ref = reference(name)
    floor = 1e-3 if name.startswith("slosh") else 1e-2
    scale = max(np.abs(ref).max(), floor)
    ratio = np.abs(sim[name] - ref).max() / scale
    assert ratio < 1e-6, f"{name}: {ratio:.3e} of its peak"
    worst = max(worst, ratio)

# Parameters and inputs act: a heavier first slosh mass, and a pitch torque, change the run.
start = {"slosh[0].mass": 900.0, "torque[1]": 500.0}
other = fmpy.simulate_fmu(fmu, start_time=0.0, stop_time=2.0, output_interval=dt, step_size=dt,
                          fmi_type="CoSimulation", output=["rates[1]"], start_values=start)
plain = fmpy.simulate_fmu(fmu, start_time=0.0, stop_time=2.0, output_interval=dt, step_size=dt,
                          fmi_type="CoSimulation", output=["rates[1]"])
assert np.abs(other["rates[1]"] - plain["rates[1]"]).max() > 1e-4
print(f"worst {worst:.3e} over {len(outputs)} outputs")
