"""fmpy drives the effector FMU of one MSD mode (server/tests/fmu/msd-effector.json) with the
vehicle's kinematics held: axial acceleration and gravity only, so the mode is a free damped
oscillator, y(t) = y0 e^(−ζωt)(cos ω_d t + ζω/ω_d sin ω_d t), and its force on the vehicle is
k y + c ẏ. Both within 1e-9 of their peaks. Usage: check_effector.py EFFECTOR.fmu"""

import sys

import numpy as np
import fmpy
from fmpy.validation import validate_fmu

fmu = sys.argv[1]
assert not validate_fmu(fmu)
md = fmpy.read_model_description(fmu)
inputs = sorted(v.name for v in md.modelVariables if v.causality == "input")
assert "omega[0]" in inputs and "acceleration[2]" in inputs and "thrust" not in inputs, inputs
# The host integrates the vehicle: the effector declares only the modes' motion and loads, never a
# vehicle state it would hold constant.
declared = [v.name for v in md.modelVariables if v.causality == "output"]
assert declared and all(n.startswith("slosh[") for n in declared), declared
outputs = ["slosh[0].displacement[0]", "slosh[0].displacement[1]", "slosh[0].force[1]", "slosh[0].force[2]"]
r = fmpy.simulate_fmu(fmu, stop_time=5, output_interval=0.01, step_size=0.01, output=outputs,
                      start_values={"acceleration[0]": 2.0, "gravity[0]": -1.625})
m, k, c = 400.0, 2000.0, 40.0
wn = np.sqrt(k / m)
z = c / (2 * np.sqrt(k * m))
wd = wn * np.sqrt(1 - z * z)
t = r["time"]
for i, y0 in enumerate([0.03, -0.01]):
    y = y0 * np.exp(-z * wn * t) * (np.cos(wd * t) + z * wn / wd * np.sin(wd * t))
    ydot = -y0 * wn * wn / wd * np.exp(-z * wn * t) * np.sin(wd * t)
    assert np.abs(r[f"slosh[0].displacement[{i}]"] - y).max() < 1e-9 * abs(y0), i
    force = k * y + c * ydot
    assert np.abs(r[f"slosh[0].force[{i + 1}]"] - force).max() < 1e-9 * np.abs(force).max(), i
print("effector FMU: the damped oscillator to 1e-9")
