"""sloshgen from Python: the documents as dicts in and out with numpy series, the same numbers
as the CLI, field errors as exceptions, the effector and the stepped lander, and runs in threads
with the GIL released. Run by tests/tests/python.rs (the venv that .ci/run makes)."""

import json
import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import threading
import time
import unittest

import numpy as np

import sloshgen

ROOT = pathlib.Path(__file__).resolve().parents[3]
REFERENCE = ROOT / "tests" / "reference"
SLOSH = os.environ.get("SLOSH_BIN")


def scenario(name):
    return json.loads((REFERENCE / "scenarios" / f"{name}.json").read_text())


class Documents(unittest.TestCase):
    def test_simulate_gives_the_result_document_with_numpy_series(self):
        doc = scenario("pub-three-tanks-mixed")
        r = sloshgen.simulate(doc)
        n = len(r["t"])
        self.assertEqual(r["rates"].shape, (n, 3))
        self.assertEqual(r["attitude"].shape, (n, 4))
        self.assertEqual(r["slosh"][0]["force"].shape, (n, 3))
        self.assertEqual(r["summary"]["method"], "dop853")
        # The same run from its JSON text gives the same numbers.
        again = sloshgen.simulate(json.dumps(doc))
        np.testing.assert_array_equal(r["rates"], again["rates"])

    @unittest.skipUnless(SLOSH, "SLOSH_BIN names the slosh binary")
    def test_simulate_is_the_clis(self):
        path = REFERENCE / "scenarios" / "pub-three-tanks-mixed.json"
        cli = json.loads(subprocess.run([SLOSH, "simulate", str(path)], check=True,
                                        capture_output=True).stdout)
        r = sloshgen.simulate(scenario("pub-three-tanks-mixed"))
        np.testing.assert_array_equal(r["rates"], np.array(cli["rates"]))
        np.testing.assert_array_equal(r["slosh"][2]["moment"], np.array(cli["slosh"][2]["moment"]))

    def test_the_reference_is_matched(self):
        doc = scenario("pub-three-tanks-mixed")
        ref = json.loads((REFERENCE / "results" / "pub-three-tanks-mixed.json").read_text())
        r = sloshgen.simulate(doc)
        scale = max(np.abs(np.array(ref["rates"])).max(), 0.01)
        self.assertLess(np.abs(r["rates"] - np.array(ref["rates"])).max() / scale, 1e-6)

    def test_bad_documents_raise_with_the_field_named(self):
        doc = scenario("pub-three-tanks-mixed")
        doc["vehicle"]["mass"] = -1
        with self.assertRaises(sloshgen.InvalidDocument) as caught:
            sloshgen.simulate(doc)
        self.assertIn("/vehicle/mass", [p for p, _ in caught.exception.errors])
        self.assertIsInstance(caught.exception, ValueError)
        with self.assertRaises(sloshgen.InvalidDocument):
            sloshgen.simulate("{not json")

    def test_compare_danger_zone_tank_and_terms(self):
        c = sloshgen.compare({"scenario": scenario("pub-three-tanks-mixed"),
                              "variants": [{"label": "full", "baseline": True},
                                           {"label": "lv", "model": {"variant": "launch-vehicle"}}]})
        self.assertEqual([v["label"] for v in c["variants"]], ["full", "lv"])
        d = sloshgen.danger_zone({
            "vehicle": {"mass": 15000, "inertia": 40000, "gimbal_distance": 2.0, "axial_acceleration": 1.625},
            "modes": [{"mass": 1503, "frequency": 1.722827, "station": 0.5}],
            "control": {"bandwidth": 1.0, "damping": 0.7}})
        self.assertTrue(d["modes"][0]["inside"])
        t = sloshgen.tank({"shape": {"kind": "cylinder", "radius": 1.0, "height": 4.0},
                           "density": 1000, "acceleration": 1.0, "fills": {"height": [2.0]}, "modes": 1})
        # Cylinder, h/R = 2: λ₁R = 1.8412 tanh(1.8412 × 2).
        lam = 1.841183781 * np.tanh(1.841183781 * 2.0)
        omega = t["fills"][0]["modes"][0]["frequency"]
        self.assertAlmostEqual(omega ** 2, lam, places=6)
        names = [term["name"] for term in sloshgen.terms()]
        self.assertIn("coriolis", names)


class Values(unittest.TestCase):
    """What a document may hold: numpy values and sequences as JSON; anything else named at its
    pointer."""

    def test_numpy_values_and_tuples_go_into_documents(self):
        doc = scenario("pub-three-tanks-mixed")
        plain = sloshgen.simulate(doc)
        doc["vehicle"]["inertia"] = np.array(doc["vehicle"]["inertia"])
        doc["vehicle"]["mass"] = np.float64(doc["vehicle"]["mass"])
        doc["vehicle"]["cg"] = tuple(np.array(doc["vehicle"]["cg"]))
        single = np.array(doc["initial"]["position"], dtype=np.float32)
        self.assertTrue(np.all(single == np.array(doc["initial"]["position"])), "exact in float32")
        doc["initial"]["position"] = single
        doc["output_interval"] = np.float64(doc["output_interval"])
        doc["duration"] = np.int64(doc["duration"])
        r = sloshgen.simulate(doc)
        np.testing.assert_array_equal(r["rates"], plain["rates"])
        # An answer's arrays go back in as they came out.
        doc["initial"]["rates"] = plain["rates"][0]
        sloshgen.simulate(doc)

    def test_a_nan_or_an_infinity_is_named_at_its_pointer(self):
        doc = scenario("pub-three-tanks-mixed")
        doc["vehicle"]["mass"] = float("nan")
        with self.assertRaises(sloshgen.InvalidDocument) as caught:
            sloshgen.simulate(doc)
        self.assertEqual([p for p, _ in caught.exception.errors], ["/vehicle/mass"])
        doc = scenario("pub-three-tanks-mixed")
        doc["initial"]["rates"] = np.array([0.0, np.inf, 0.0])
        with self.assertRaises(sloshgen.InvalidDocument) as caught:
            sloshgen.simulate(doc)
        self.assertEqual([p for p, _ in caught.exception.errors], ["/initial/rates/1"])

    def test_a_value_json_has_no_form_for_is_a_type_error_at_its_pointer(self):
        doc = scenario("pub-three-tanks-mixed")
        doc["vehicle"]["mass"] = {1, 2}
        with self.assertRaisesRegex(TypeError, "/vehicle/mass: a set"):
            sloshgen.simulate(doc)
        doc = scenario("pub-three-tanks-mixed")
        doc["slosh"][0]["a/b"] = b"bytes"
        with self.assertRaisesRegex(TypeError, "/slosh/0/a~1b: a bytes"):
            sloshgen.simulate(doc)
        loop = {}
        loop["self"] = loop
        with self.assertRaises(sloshgen.InvalidDocument) as caught:
            sloshgen.simulate(loop)
        self.assertIn("nests deeper", str(caught.exception))

    def test_the_exception_classes_have_their_names(self):
        self.assertEqual(sloshgen.InvalidDocument.__name__, "InvalidDocument")
        self.assertEqual(sloshgen.SimulationError.__name__, "SimulationError")
        self.assertTrue(issubclass(sloshgen.InvalidDocument, ValueError))


class Hosts(unittest.TestCase):
    def test_vector_arguments_are_any_sequences_of_numbers(self):
        doc = scenario("pub-three-tanks-mixed")
        model = sloshgen.Model(doc)
        model.set_inputs(0.0, [0, 100, 0])
        other = sloshgen.Model(doc)
        other.set_inputs(0.0, np.array([0.0, 100.0, 0.0]))
        model.step(0.1)
        other.step(0.1)
        np.testing.assert_array_equal(model.state, other.state)
        e = sloshgen.Effector(doc)
        s, f = e.condense([0.01, -0.02, 0.03], (0.2, 0.0, -1.6), [0, 0, 0], list(e.initial_state()))
        s2, f2 = e.condense(np.array([0.01, -0.02, 0.03]), np.array([0.2, 0.0, -1.6]),
                            np.zeros(3, dtype=np.float32), e.initial_state())
        np.testing.assert_array_equal(s, s2)
        np.testing.assert_array_equal(e.loads([1.5, 0, 0, 0, 0, 0]), e.loads(np.array([1.5, 0, 0, 0, 0, 0])))
        with self.assertRaisesRegex(TypeError, "torque must be a sequence of 3 numbers"):
            model.set_inputs(0.0, "abc")
        with self.assertRaisesRegex(ValueError, "torque has 2 entries"):
            model.set_inputs(0.0, [1, 2])


    def test_the_stepped_model_follows_the_simulation(self):
        doc = scenario("pub-three-tanks-mixed")
        r = sloshgen.simulate(doc)
        model = sloshgen.Model(doc)
        dt = doc["output_interval"]
        for _ in range(50):
            model.step(dt)
        self.assertAlmostEqual(model.time, r["t"][50], places=9)
        np.testing.assert_allclose(model.state[10:13], r["rates"][50], atol=1e-8)
        self.assertEqual(model.loads().shape, (3, 6))

    def test_the_effector_gives_its_implicit_form(self):
        e = sloshgen.Effector(scenario("pub-three-tanks-mixed"))
        s, f = e.condense(np.array([0.01, -0.02, 0.03]), np.array([0.2, 0.0, -1.6]),
                          np.zeros(3), e.initial_state())
        self.assertEqual(s.shape, (6, 6))
        u = np.array([1.5, 0.01, -0.02, 0.001, 0.002, -0.001])
        loads = e.loads(u)
        # The loads are F − S u, summed over the modes.
        np.testing.assert_allclose(loads.sum(axis=0), f - s @ u, atol=1e-9)
        self.assertEqual(e.derivative(u).shape, (e.state_len,))
        with self.assertRaises(ValueError):
            e.loads(np.zeros(5))

    def test_effector_calls_out_of_order_or_overflowing_are_errors(self):
        e = sloshgen.Effector(scenario("pub-three-tanks-mixed"))
        u = np.zeros(6)
        with self.assertRaisesRegex(sloshgen.SimulationError, "call condense first"):
            e.loads(u)
        with self.assertRaisesRegex(sloshgen.SimulationError, "call condense first"):
            e.derivative(u)
        with self.assertRaisesRegex(sloshgen.SimulationError, "not finite"):
            e.condense(np.array([0.0, 1e200, 0.0]), np.array([0.2, 0.0, -1.6]),
                       np.zeros(3), e.initial_state())


    def test_an_effector_with_tanks_follows_the_burn(self):
        doc = json.loads((ROOT / "eom-core" / "scenarios" / "lander-tanks.json").read_text())
        e = sloshgen.Effector(doc)
        args = (np.array([0.01, 0.02, -0.01]), np.array([-1.0, 0.2, -1.2]), np.zeros(3), e.initial_state())
        s0, _ = e.condense(*args)
        e.set_time(25.0)
        s25, _ = e.condense(*args)
        # The slosh masses drained: the modes' mass share is smaller.
        self.assertLess(s25[0, 0], s0[0, 0])


class Threads(unittest.TestCase):
    def test_a_run_releases_the_gil(self):
        # A run of about a third of a second (RK4 at 0.1 ms) in a thread: this thread's Python
        # runs meanwhile only if the run let go of the GIL.
        doc = scenario("pub-three-tanks-mixed")
        doc["integrator"] = {"method": "rk4", "step": 1e-4}
        ended = []

        def run():
            sloshgen.simulate(doc)
            ended.append(time.perf_counter())

        worker = threading.Thread(target=run)
        worker.start()
        time.sleep(0.05)
        here = time.perf_counter()  # runs only once this thread holds the GIL again
        worker.join()
        self.assertLess(here, ended[0], "this thread waited for the run: the GIL was held")

    def test_runs_in_threads_give_each_its_own_answer(self):
        doc = scenario("pub-three-tanks-mixed")
        alone = sloshgen.simulate(doc)["rates"]
        out = [None] * 4

        def run(i):
            out[i] = sloshgen.simulate(doc)["rates"]

        threads = [threading.Thread(target=run, args=(i,)) for i in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        for r in out:
            np.testing.assert_array_equal(r, alone)


    def test_threads_share_a_model_one_call_at_a_time(self):
        # 16 threads stepping one Model: every step is taken, none refused ("Already borrowed").
        model = sloshgen.Model(scenario("pub-three-tanks-mixed"))
        errors = []

        def run():
            try:
                for _ in range(5):
                    model.step(0.01)
                    model.state
            except Exception as e:  # noqa: BLE001 - the test reports any
                errors.append(e)

        threads = [threading.Thread(target=run) for _ in range(16)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        self.assertEqual(errors, [])
        self.assertAlmostEqual(model.time, 16 * 5 * 0.01, places=9)


class Campaigns(unittest.TestCase):
    def campaign(self, runs):
        doc = json.loads((ROOT / "eom-core" / "scenarios" / "campaign-closed-loop.json").read_text())
        doc["runs"] = runs
        doc["output"]["overlay"] = min(runs, doc["output"].get("overlay", runs))
        return doc

    def test_threads_and_progress(self):
        doc = self.campaign(12)
        calls = []
        one = sloshgen.monte_carlo(doc, threads=1, progress=lambda done, total: calls.append((done, total)))
        every = sloshgen.monte_carlo(doc)
        # The runs' draws depend only on the seed and the index: the same answer on any threads.
        self.assertEqual(json.dumps(one["statistics"], default=list, sort_keys=True),
                         json.dumps(every["statistics"], default=list, sort_keys=True))
        self.assertEqual(calls[-1], (12, 12))
        self.assertTrue(all(a[0] <= b[0] for a, b in zip(calls, calls[1:])), calls)
        with self.assertRaisesRegex(ValueError, "threads must be from 1 to 1024"):
            sloshgen.monte_carlo(doc, threads=0)
        with self.assertRaisesRegex(TypeError, "progress must be callable"):
            sloshgen.monte_carlo(doc, progress=3)

    def test_histories_are_refused_with_where_to_get_them(self):
        doc = self.campaign(2)
        doc["output"]["histories"] = {"signals": ["rate"], "interval": 0.1}
        with self.assertRaises(sloshgen.InvalidDocument) as caught:
            sloshgen.monte_carlo(doc)
        [(pointer, message)] = caught.exception.errors
        self.assertEqual(pointer, "/output/histories")
        self.assertIn("--histories", message)

    def test_a_progress_callback_that_raises_stops_the_campaign(self):
        doc = self.campaign(2000)

        def stop(done, total):
            raise RuntimeError(f"stop at {done} of {total}")

        started = time.perf_counter()
        with self.assertRaisesRegex(RuntimeError, "stop at"):
            sloshgen.monte_carlo(doc, progress=stop)
        # 2000 runs take about half a minute here; stopped at the first report.
        self.assertLess(time.perf_counter() - started, 5.0)


def worked_lander(station, zeta):
    """The planar worked lander of the literature's §2.3 as a scenario (both planes alike): 15 t,
    40 000 kg m² about the composite CG, the gimbal 2 m aft, 1.625 m/s², one 1503 kg MSD at
    1.722827 rad/s at `station`, PD for 1 rad/s and ζ = 0.7 on the rigid body."""
    m_t, m_s, inertia, l_g, a, omega = 15000.0, 1503.0, 40000.0, 2.0, 1.625, 1.722827
    thrust = m_t * a
    m_r = m_t - m_s
    i_r = inertia - m_s * station ** 2 * m_t / m_r
    return {
        "gravity": [0, 0, 0],
        "vehicle": {"mass": m_r, "cg": [-m_s * station / m_r, 0, 0],
                    "inertia": [[30000, 0, 0], [0, i_r, 0], [0, 0, i_r]]},
        "thrust": {"magnitude": thrust, "point": [-l_g, 0, 0]},
        "slosh": [{"type": "msd", "mass": m_s, "stiffness": m_s * omega ** 2,
                   "damping": 2 * m_s * omega * zeta, "position": [station, 0, 0]}],
        "control": {"gimbal": {"kp": inertia / (thrust * l_g), "kd": 1.4 * inertia / (thrust * l_g)}},
        "initial": {"position": [0, 0, 0], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0],
                    "rates": [0, 0, 0]},
        "duration": 10, "output_interval": 0.1,
    }


class Stability(unittest.TestCase):
    """The loop model the answer exports, in python-control: the same margins, crossing
    frequencies and L(jω)."""

    def loop(self, answer):
        import control
        lm = answer["loop_model"]
        return control.ss(lm["A"], lm["B"], lm["C"], lm["D"])

    def test_python_control_finds_the_same_margins(self):
        import control
        for station, zeta in [(0.5, 0.005), (1.0, 0.01), (-0.6, 0.002)]:
            a = sloshgen.stability({"scenario": worked_lander(station, zeta)})
            gm, pm, _, wpc, wgc, _ = control.stability_margins(self.loop(a), returnall=True)
            ours_gain = a["margins"]["gain"]
            self.assertEqual(len(ours_gain), len(wpc), (station, ours_gain, wpc))
            for g, w, m in zip(ours_gain, sorted(wpc), [x for _, x in sorted(zip(wpc, gm))]):
                np.testing.assert_allclose(g["frequency"], w, rtol=1e-6)
                np.testing.assert_allclose(g["margin_db"], 20 * np.log10(m), rtol=1e-6)
            ours_phase = a["margins"]["phase"]
            self.assertEqual(len(ours_phase), len(wgc), (station, ours_phase, wgc))
            for p, w, m in zip(ours_phase, sorted(wgc), [x for _, x in sorted(zip(wgc, pm))]):
                np.testing.assert_allclose(p["frequency"], w, rtol=1e-6)
                np.testing.assert_allclose(p["margin_deg"], m, rtol=1e-6)

    def test_python_control_gives_the_same_loop_response(self):
        import control
        lander = json.loads((ROOT / "eom-core" / "scenarios" / "lander-closed-loop.json").read_text())
        c = lander["control"]
        for field in ("sample_rate", "rcs"):
            c.pop(field)
        for field in ("time_constant", "rate_limit"):
            c["gimbal"].pop(field)
        for doc in ({"scenario": worked_lander(0.5, 0.005)}, {"scenario": lander, "time": 12.0}):
            a = sloshgen.stability(doc)
            w = a["response"]["frequency"]
            expected = control.frequency_response(self.loop(a), w).complex.ravel()
            ours = 10 ** (a["response"]["magnitude_db"] / 20) * np.exp(1j * np.radians(a["response"]["phase_deg"]))
            self.assertLess(np.max(np.abs(ours - expected) / np.abs(expected)), 1e-6)

    def test_linearize_gives_the_plant_with_its_names(self):
        doc = {"scenario": worked_lander(0.5, 0.005)}
        model = sloshgen.linearize(doc)
        n = len(model["states"])
        self.assertEqual(model["A"].shape, (n, n))
        self.assertEqual(model["B"].shape, (n, len(model["inputs"])))
        self.assertEqual(model["C"].shape, (len(model["outputs"]), n))
        self.assertEqual(model["inputs"][:2], ["command.pitch", "command.yaw"])
        np.testing.assert_array_equal(model["A"], sloshgen.stability(doc)["model"]["A"])
        with self.assertRaises(sloshgen.InvalidDocument) as caught:
            sloshgen.linearize({"scenario": worked_lander(0.5, 0.0), "time": 99})
        self.assertIn("/time", [p for p, _ in caught.exception.errors])


# The child of the Ctrl-C tests: starts a long call, says so, and reports when the interrupt
# arrived (or that the call finished), then checks that the module works on and that the wakeup
# fd it borrowed is back.
CHILD = textwrap.dedent("""
    import json, pathlib, signal, sys, time
    import sloshgen
    root = pathlib.Path(sys.argv[2])
    doc = json.loads((root / "tests/reference/scenarios/pub-three-tanks-mixed.json").read_text())
    kind = sys.argv[1]
    if kind == "simulate":
        doc["integrator"] = {"method": "rk4", "step": 1e-5}
        call = lambda: sloshgen.simulate(doc)
    elif kind == "step":
        doc["integrator"] = {"method": "rk4", "step": 5e-5}
        model = sloshgen.Model(doc)
        call = lambda: model.step(200.0)
    else:
        c = json.loads((root / "eom-core/scenarios/campaign-closed-loop.json").read_text())
        c["runs"] = 2000
        progress = (lambda done, total: None) if kind == "progress" else None
        call = lambda: sloshgen.monte_carlo(c, progress=progress)
    print("ready", flush=True)
    try:
        call()
        print("finished", flush=True)
    except KeyboardInterrupt:
        print("interrupted", time.time(), flush=True)
    if kind == "step":
        assert model.time == 0.0, model.time
        model.step(0.01)
    assert signal.set_wakeup_fd(-1) == -1, "the wakeup fd is put back"
    sloshgen.simulate(json.loads((root / "tests/reference/scenarios/pub-three-tanks-mixed.json").read_text()))
    print("ok", flush=True)
""")


class CtrlC(unittest.TestCase):
    """A real SIGINT a second into a long call raises KeyboardInterrupt within 100 ms."""

    def interrupt(self, kind):
        child = subprocess.Popen([sys.executable, "-c", CHILD, kind, str(ROOT)],
                                 stdout=subprocess.PIPE, text=True)
        try:
            self.assertEqual(child.stdout.readline().strip(), "ready")
            time.sleep(1.0)
            sent = time.time()
            child.send_signal(signal.SIGINT)
            line = child.stdout.readline().split()
            self.assertEqual(line[:1], ["interrupted"], f"{kind}: {line}")
            self.assertLess(float(line[1]) - sent, 0.1, kind)
            self.assertEqual(child.stdout.readline().strip(), "ok")
            self.assertEqual(child.wait(timeout=60), 0)
        finally:
            child.kill()
            child.wait()

    def test_simulate(self):
        self.interrupt("simulate")

    def test_model_step(self):
        self.interrupt("step")

    def test_monte_carlo(self):
        self.interrupt("monte_carlo")

    def test_monte_carlo_with_progress(self):
        self.interrupt("progress")


if __name__ == "__main__":
    unittest.main()
