#!/usr/bin/env python3
"""Tests of the Python module `vigil` (python/): import, configuration, a short simulated flight
scored by its metrics, determinism, datasets and the streaming Navigator.

Run by ctest (python_module) with PYTHONPATH=<build>/python; by hand:
    PYTHONPATH=build/python python3 python/tests/test_vigil.py -v
Plain unittest, no numpy: the module returns lists, so any Python 3 with the module runs this.
"""
import math
import os
import tempfile
import unittest

import vigil

# A 40 s zigzag: GPS + IMU start, GPS until its loss at 29.8 s (the scenario's default outage),
# then 10 s on camera and air data. A few seconds of CPU.
SCENARIO = "zigzag_level"
SEED = 5
DURATION_S = 40.0
# Timing figures differ from run to run; every other metric must be identical for one seed.
TIMING_KEYS = {"wall_s", "realtime_factor", "frame_ms_mean", "frame_ms_p99",
               "triangulation_ms_per_frame", "update_ms_per_frame", "backend_solve_ms_mean",
               "backend_solve_ms_p99", "backend_ms_per_keyframe"}


def short_flight_config(seed=SEED):
    return vigil.Config.for_scenario(SCENARIO, seed=seed,
                                     sets=["run.duration_s=%g" % DURATION_S])


def same(a, b):
    """Equal, NaN equal to NaN (metrics use NaN for figures that do not apply)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


class ModuleTest(unittest.TestCase):
    def test_every_public_function_and_class_has_a_docstring(self):
        self.assertIn("GPS-denied", vigil.__doc__)
        public = [n for n in dir(vigil) if not n.startswith("_")]
        for name in ["Config", "Dataset", "Navigator", "RunResult", "InputError", "run_scenario",
                     "run_dataset", "run", "simulate", "read_dataset", "evaluate",
                     "read_run_folder", "scenario_names", "scenario_presets"]:
            self.assertIn(name, public)
        for name in public:
            obj = getattr(vigil, name)
            if callable(obj) and name != "InputError":
                self.assertTrue(obj.__doc__ and obj.__doc__.strip(), name + " has no docstring")
        for cls in (vigil.Config, vigil.Navigator, vigil.Dataset, vigil.RunResult):
            for attr in [a for a in vars(cls) if not a.startswith("_")]:
                self.assertTrue(getattr(cls, attr).__doc__, cls.__name__ + "." + attr)

    def test_input_error_is_a_value_error(self):
        self.assertTrue(issubclass(vigil.InputError, ValueError))


class ConfigTest(unittest.TestCase):
    def test_defaults_sets_and_typed_values(self):
        cfg = vigil.Config()
        self.assertEqual(cfg.seed, 1)
        self.assertEqual(cfg.scenario, "straight_level")
        cfg.set("estimator.initial.p_m=0.25", "run.seed=9")
        cfg["sim.g_N"] = (0, 0, 9.8)
        cfg.update({"run.init_source": "truth", "run.end_at_last_frame": False})
        cfg.duration_s = 12.5
        self.assertEqual(cfg["estimator.initial.p_m"], 0.25)
        self.assertEqual(cfg.seed, 9)
        self.assertEqual(cfg["sim.g_N"], [0.0, 0.0, 9.8])
        self.assertEqual(cfg["run.init_source"], "truth")
        self.assertIs(cfg["run.end_at_last_frame"], False)
        self.assertEqual(cfg.get("run")["duration_s"], 12.5)
        self.assertEqual(cfg.to_dict()["run"]["seed"], 9)

    def test_bad_input_raises_with_the_key_and_leaves_the_config_unchanged(self):
        cfg = vigil.Config(sets=["run.duration_s=5"])
        with self.assertRaises(vigil.InputError) as e:
            cfg.set("run.no_such_key=1")
        self.assertIn("run.no_such_key", str(e.exception))
        with self.assertRaises(ValueError) as e:
            cfg.set("run.duration_s=-1")
        self.assertIn("run.duration_s", str(e.exception))
        self.assertEqual(cfg.sets, ["run.duration_s=5"])
        self.assertEqual(cfg.duration_s, 5.0)
        with self.assertRaises(KeyError):
            cfg["run.no_such_key"]

    def test_dump_loads_back_identically(self):
        cfg = vigil.Config(sets=["estimator.initial.p_m=0.2", "run.seed=3"])
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "resolved.yaml")
            with open(path, "w") as f:
                f.write(cfg.dump())
            again = vigil.Config(files=[path])
        self.assertEqual(again.dump(), cfg.dump())
        self.assertEqual(again.seed, 3)

    def test_presets(self):
        presets = {p["name"]: p for p in vigil.scenario_presets()}
        self.assertIn("city_images", presets)
        cfg = vigil.Config.for_scenario("city_images", seed=4)
        self.assertEqual(cfg.scenario, presets["city_images"]["base_scenario"])
        self.assertEqual(cfg.seed, 4)
        self.assertEqual(cfg.preset, "city_images")
        self.assertIsNone(vigil.Config.for_scenario("zigzag_level").preset)
        self.assertIn("zigzag_level", vigil.scenario_names())


class ShortFlightTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.result = vigil.run_scenario(short_flight_config())

    def test_metrics_are_finite_and_sane(self):
        self.assertEqual(self.result.name, SCENARIO)
        self.assertEqual(self.result.seed, SEED)
        m = self.result.metrics
        self.assertEqual(m["status_final"], "ok")
        self.assertEqual(m["init_source"], "gps")
        self.assertAlmostEqual(m["flight_s"], DURATION_S, delta=0.5)
        self.assertGreater(m["distance_m"], 500.0)  # ~25 m/s
        # Generous bounds: the filter drifts ~0.1 % here; a broken filter is off by 100s of m.
        for key in ["drift_pct_final", "e2d_final_m", "e2d_max_m", "ate_m", "nees_pos_mean",
                    "drift_pct_from_gps_loss"]:
            self.assertTrue(math.isfinite(m[key]), key)
        self.assertLess(m["drift_pct_final"], 2.0)
        self.assertLess(m["e2d_final_m"], 20.0)
        self.assertLess(m["ate_m"], 20.0)
        self.assertLess(m["nees_pos_mean"], 30.0)  # 3 dof: ~3 when consistent
        self.assertAlmostEqual(m["gps_loss_t_s"], 29.8, delta=0.5)
        self.assertGreater(m["gps_fixes_accepted"], 50)  # 5 Hz for ~27 s after the start
        self.assertGreater(m["camera_frames"], 0)

    def test_trajectory_columns(self):
        r = self.result
        est, err, truth = r.estimate, r.errors, r.truth
        n = len(est["t_ns"])
        # run.estimate_rate_hz 20 from the GPS + IMU start (a few seconds of fixes) to the end.
        span_s = (est["t_ns"][-1] - est["t_ns"][0]) * 1e-9
        self.assertGreater(span_s, DURATION_S - 8.0)
        self.assertAlmostEqual(n, span_s * 20.0 + 1, delta=2)
        for key, column in est.items():
            self.assertEqual(len(column), n, key)
        self.assertTrue(all(b > a for a, b in zip(est["t_ns"], est["t_ns"][1:])))
        self.assertGreater(len(err["t_ns"]), 0)
        self.assertEqual(len(truth["t_ns"]), len(err["t_ns"]))
        for s in est["sigma_p_N"]:
            self.assertTrue(all(math.isfinite(x) and x > 0 for x in s))
        q = est["q_BN"][-1]
        self.assertAlmostEqual(sum(x * x for x in q), 1.0, places=9)
        # The errors are estimate - truth: the final horizontal error is the metric's.
        e = err["err_p_N"][-1]
        self.assertAlmostEqual(math.hypot(e[0], e[1]), r.metrics["e2d_final_m"], places=9)
        kinds = set(r.updates["kind"])
        self.assertIn("gps_position", kinds)
        self.assertIn("camera", kinds)

    def test_written_trajectory_is_the_back_ends(self):
        # GPS and the MSCKF: the back end is on, and writes a pose at every estimate's time.
        r = self.result
        self.assertEqual(r.metrics["backend"], "pose_graph")
        written = r.written
        self.assertEqual(written["t_ns"], r.estimate["t_ns"])
        self.assertEqual(len(written["p_NB"]), len(written["t_ns"]))
        self.assertTrue(math.isfinite(r.metrics["backend_ate_m"]))

    def test_same_seed_same_result_other_seed_another(self):
        again = vigil.run_scenario(short_flight_config())
        for key, value in self.result.metrics.items():
            if key not in TIMING_KEYS:
                self.assertTrue(same(value, again.metrics[key]), key)
        self.assertEqual(again.estimate, self.result.estimate)
        other = vigil.run_scenario(short_flight_config(), seed=SEED + 1)
        self.assertEqual(other.seed, SEED + 1)
        self.assertNotEqual(other.estimate["p_NB"], self.result.estimate["p_NB"])

    def test_metrics_only_run_matches(self):
        lean = vigil.run_scenario(short_flight_config(), keep_trajectory=False)
        self.assertEqual(lean.estimate["t_ns"], [])
        self.assertEqual(lean.metrics["e2d_final_m"], self.result.metrics["e2d_final_m"])


class DatasetTest(unittest.TestCase):
    def test_simulate_write_read_run(self):
        cfg = vigil.Config(sets=["run.duration_s=20"])
        data = vigil.simulate(cfg, seed=2)
        counts = data.counts
        self.assertGreater(counts["imu"], 1000)
        self.assertGreater(counts["gps"], 0)
        self.assertEqual(counts["truth"], counts["imu"])
        self.assertEqual(len(data.imu["a_B"]), counts["imu"])
        self.assertEqual(vigil.simulate(cfg, seed=2).imu, data.imu)  # bit for bit
        with tempfile.TemporaryDirectory() as tmp:
            data.write(tmp)
            back = vigil.read_dataset(tmp)
            self.assertEqual(back.counts["imu"], counts["imu"])
            self.assertEqual(back.counts["gps"], counts["gps"])
            self.assertEqual(back.imu["t_ns"], data.imu["t_ns"])
        r = vigil.run(data, cfg)
        self.assertEqual(r.metrics["status_final"], "ok")
        self.assertLess(r.metrics["e2d_final_m"], 20.0)
        self.assertGreater(r.metrics["gps_fixes_accepted"], 0)

    def test_missing_folder_raises(self):
        with self.assertRaises(vigil.InputError) as e:
            vigil.read_dataset("/nonexistent/vigil/dataset")
        self.assertIn("/nonexistent/vigil/dataset", str(e.exception))

    def test_euroc_snippet(self):
        root = os.environ.get("VIGIL_SHARED_DATA_DIR", "")
        path = os.path.join(root, "euroc_v101_micro")
        if not root or not os.path.isdir(path):
            self.skipTest("shared EuRoC snippet not found (VIGIL_SHARED_DATA_DIR=%r)" % root)
        data = vigil.read_dataset(path)
        self.assertEqual(data.g_N, [0.0, 0.0, -9.81])  # EuRoC's world is z-up
        self.assertGreater(data.counts["imu"], 0)
        self.assertGreater(data.counts["truth"], 0)
        self.assertTrue(data.has_camera)


class NavigatorTest(unittest.TestCase):
    def test_streamed_flight_is_gps_aided_and_close_to_the_truth(self):
        # The first 25 s: GPS throughout (it is lost at 29.8 s in the default scenarios).
        cfg = vigil.Config(sets=["sim.scenario=zigzag_level"])
        data = vigil.simulate(cfg, seed=7)
        imu, gps, baro, truth = data.imu, data.gps, data.baro, data.truth
        end_ns = imu["t_ns"][0] + int(25e9)
        latency_ns = int(round(data.gps_latency_s * 1e9))
        events = [(t, 0, i) for i, t in enumerate(imu["t_ns"]) if t <= end_ns]
        events += [(t + latency_ns, 1, i) for i, t in enumerate(gps["t_ns"]) if t <= end_ns]
        events += [(t, 2, i) for i, t in enumerate(baro["t_ns"]) if t <= end_ns]
        events.sort()
        nav = vigil.Navigator(cfg)
        nav.expect_gps()
        for t, kind, i in events:
            if kind == 0:
                nav.push_imu(t, imu["w_B"][i], imu["a_B"][i])
            elif kind == 1:
                nav.push_gps(gps["t_ns"][i], gps["p_N"][i], sigma_p=gps["sigma_p"][i])
            else:
                nav.push_baro(t, baro["pressure_altitude_m"][i])
        nav.flush()
        outputs = nav.drain()
        self.assertEqual(nav.status, "gps_aided")
        self.assertEqual(nav.init_source, "gps")
        self.assertEqual(nav.stats["imu_pushed"], sum(1 for e in events if e[1] == 0))
        self.assertEqual(nav.stats["imu_refused"], 0)
        self.assertGreater(len(outputs), 1000)  # one per IMU sample once started
        self.assertEqual(nav.buffered, 0)
        self.assertEqual(nav.drain(), [])
        last = outputs[-1]
        self.assertEqual(last.t_ns, nav.latest.t_ns)
        j = truth["t_ns"].index(last.t_ns)
        self.assertLess(math.dist(last.p_NB, truth["p_NB"][j]), 5.0)
        self.assertTrue(all(0 < s < 10 for s in last.sigma_p_N))
        updates = nav.drain_updates()
        self.assertGreater(sum(1 for u in updates if u.kind == "gps_position" and u.accepted), 50)
        statuses = [s["status"] for s in nav.drain_status_changes()]
        self.assertIn("gps_aided", statuses)

    def test_refusals_and_bad_input(self):
        nav = vigil.Navigator(max_outputs=0)
        nav.push_imu(1000, [0, 0, 0], [0, 0, -9.81])
        nav.push_imu(1000, [0, 0, 0], [0, 0, -9.81])  # not increasing: refused, not fused
        refusals = nav.drain_refusals()
        self.assertEqual([(r.sensor, r.cause) for r in refusals], [("imu", "out_of_order")])
        with self.assertRaises(vigil.InputError):
            nav.push_gps(2000, [0, 0, 0])  # no accuracy
        with self.assertRaises(vigil.InputError):
            nav.push_imu(3000, [0, 0], [0, 0, 0])


if __name__ == "__main__":
    unittest.main()
