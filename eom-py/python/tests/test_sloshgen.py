"""sloshgen from Python: the documents as dicts in and out with numpy series, the same numbers
as the CLI, field errors as exceptions, the effector and the stepped lander, and runs in threads
with the GIL released. Run by tests/tests/python.rs (the venv that .ci/run makes)."""

import json
import os
import pathlib
import subprocess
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


class Hosts(unittest.TestCase):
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


if __name__ == "__main__":
    unittest.main()
