"""Break the build on purpose, once per test that guards a behaviour, and check the test fails.

Each entry changes one line of the code (the behaviour a test names), runs that test, and
restores the file; a test that still passes on the broken build is reported as MISSED. Not
collected by pytest (it edits the source tree); run it by hand on a clean checkout:

    python tests/break_checks.py [--only NAME ...] [--out docs/break_checks.md]

It prints a table and writes it (markdown, with the commit it ran at) to ``--out``; a break
counts as caught only when its test fails on an assertion, and one whose test cannot be
collected, selects nothing or crashes is reported as an error. Exit code 1 if any break is
missed or in error.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: (name, file, the code, the broken code, the test that must fail).
BREAKS = [
    (
        "the camera sees the liquid's own level, not the scored height",
        "pour_gym/liquid/flow.py",
        "        z = self.surface_z()",
        "        z = self.cup_pose.position[2] + self.cup.floor_z"
        " + self.true_cup_height_mm() * 1e-3",
        "tests/test_surface.py -k not_read_the_score",
    ),
    (
        "a transparent surface refracts at its local normal",
        "pour_gym/sensing/liquid_kernels.py",
        "            tx, ty, tz = eta * dx + k * nx, eta * dy + k * ny, eta * dz + k * nz",
        "            tx, ty, tz = eta * dx, eta * dy, eta * dz + k",
        "tests/test_surface.py -k tilted_plane",
    ),
    (
        "the stream plunging into the particles is not their surface",
        "pour_gym/liquid/surface.py",
        "        loose = v[:, 2] < -self.falling",
        "        loose = v[:, 2] < -1e9",
        "tests/test_surface.py -k digs_the_surface",
    ),
    (
        "a particle holds its calibrated rest volume",
        "pour_gym/liquid/particles.py",
        "        k = cfg.rest_volume",
        "        k = 1.0",
        "tests/test_surface.py -k stands_at_the_volume_height",
    ),
    (
        "a surface that lenses the pattern does not match",
        "pour_gym/sensing/liquid_kernels.py",
        "            if q3 - q1 > 1.349 * spread_px:",
        "            if q3 - q1 > 1e9:",
        "tests/test_surface.py -k rippled",
    ),
    (
        "a stream is returned only where it fills the correlation window",
        "pour_gym/sensing/liquid_kernels.py",
        "            elif frac >= lost_frac:",
        "            elif frac >= 1e9:",
        "tests/test_sensing.py -k fills_the_correlation_window",
    ),
    (
        "a stream is as thick as its flow",
        "pour_gym/liquid/flow.py",
        "        q = self._vol * 1e-6 / self._dt_sub",
        "        q = np.full(len(p), 1e-5)",
        "tests/test_sensing.py -k as_thick_as_their_flow",
    ),
    (
        "the flow liquid's crater is forced by the stream that lands",
        "pour_gym/liquid/flow.py",
        "            xy, flux = self._p[k, :2], landed_m3 / dt * speed",
        "            xy, flux = self._p[k, :2], 0.0",
        "tests/test_surface.py -k dug_under_the_stream",
    ),
    (
        "a replayed step is the one whose poses it was solved with",
        "pour_gym/liquid/particles.py",
        "            key = replay.digest(self._history, poses, float(dt))",
        "            key = replay.digest(self._history, float(dt))",
        "tests/test_replay.py::test_a_replayed_prefix_then_solved_steps_equal_a_pour_solved_throughout",
    ),
    (
        "a step keyed without the cup is the one whose poses it was solved with",
        "pour_gym/liquid/particles.py",
        "                free = replay.digest(self._free, poses, float(dt))",
        "                free = replay.digest(self._free, float(dt))",
        "tests/test_replay.py -k part_before",
    ),
    (
        "a step that queried the cup near it is keyed with the cup",
        "pour_gym/liquid/particles.py",
        "        if free is not None and self._probe[3] == 0.0:",
        "        if free is not None:",
        "tests/test_replay.py -k other_empty_cups",
    ),
    (
        "the kernels count the cup's queries inside the probe",
        "pour_gym/liquid/pbf_kernels.py",
        "        probe[3] += 1.0",
        "        probe[3] += 0.0",
        "tests/test_replay.py -k other_empty_cups",
    ),
    (
        "a replay restores the velocities too",
        "pour_gym/liquid/particles.py",
        "        return (self._x, self._v, self._active, self._region)",
        "        return (self._x, self._active, self._region)",
        "tests/test_replay.py::test_a_replayed_prefix_then_solved_steps_equal_a_pour_solved_throughout",
    ),
    (
        "the grid runs a fill's pours in one process, across empty cups",
        "pour_gym/commands/evaluate/runner.py",
        "    cup = spec.cup if spec.initial_cup_height_mm > 0 else None",
        "    cup = spec.cup",
        "tests/test_replay.py::test_the_grid_runs_pours_of_one_fill_together",
    ),
    (
        "resume refuses another run's rows",
        "pour_gym/commands/evaluate/runner.py",
        "            if old != info:",
        "            if False:",
        "tests/test_evaluate.py::test_interrupted_run_resumes_to_the_same_rows",
    ),
    (
        "--pours outside the grid's range is refused",
        "pour_gym/commands/evaluate/grid.py",
        "    if not 1 <= n_pours <= per:",
        "    if False:",
        "tests/test_evaluate.py -k bad_input",
    ),
    (
        "a bad agent option is one line",
        "agents/p_controller.py",
        '                f"bad {what} option {item!r}; valid: key=value with key one of '
        "{', '.join(fields)}\"",
        '                f"option {item!r} not understood"',
        "tests/test_agents.py::test_agent_specs_and_bad_ones",
    ),
    (
        "particle region labels are the geometry's",
        "pour_gym/liquid/pbf_kernels.py",
        "                r = REGION_BOTTLE if c == 0 else REGION_CUP",
        "                r = REGION_BOTTLE",
        "tests/test_liquid.py::test_region_labels_match_an_independent_geometric_test_mid_pour",
    ),
    (
        "the bottle occludes the cup",
        "pour_gym/sensing/camera.py",
        "            bp.position[None],",
        "            bp.position[None] + 1.0,",
        "tests/test_sensing.py::test_occluding_bottle_gives_height_or_honest_nothing",
    ),
    (
        "noise-free depth is quantised to 1/8 px",
        "pour_gym/sensing/raycast.py",
        "            dq = np.round(d / subpixel) * subpixel",
        "            dq = d",
        "tests/test_sensing.py::test_noise_free_camera_is_quantised_only",
    ),
    (
        "Eq. 1 brings the water back (Table 1)",
        "pour_gym/sensing/perception.py",
        "    return float(s / (s - c))",
        "    return float(s / (s - c)) * 1.05",
        "tests/test_sensing.py::test_table1_water",
    ),
    (
        "the per-step window holds the liquid region",
        "pour_gym/sensing/height.py",
        "_WINDOW_MARGIN_PX = 9",
        "_WINDOW_MARGIN_PX = -8",
        "tests/test_sensing.py -k window",
    ),
    (
        "the compiled liquid surface is the numpy one",
        "pour_gym/sensing/liquid_kernels.py",
        "                z[i, j] = t",
        "                z[i, j] = t + 0.001",
        "tests/test_sensing.py -k compiled_liquid",
    ),
    (
        "the reset's full frame redoes the crop's shadows",
        "pour_gym/sensing/camera.py",
        "            raycast.device_shadow(disp[rows], finite[rows], shadow[rows])",
        "            pass",
        "tests/test_sensing.py::test_full_frame_at_rest_is_the_whole_device_model",
    ),
    (
        "the wrist follows the ramped command",
        "pour_gym/world/scene.py",
        "            angle += cmd * self.substep",
        "            angle += target * self.substep",
        "tests/test_world.py",
    ),
    (
        "the same seed draws the same task",
        "pour_gym/task.py",
        '    liquid = fixed.get("liquid") or str(rng.choice(sorted(LIQUIDS)))',
        '    liquid = fixed.get("liquid") or str(np.random.default_rng().choice(sorted(LIQUIDS)))',
        "tests/test_env.py -k depend",
    ),
    (
        "a kept world starts each episode afresh",
        "pour_gym/sensing/height.py",
        "        self.filter.reset(0.0)",
        "        pass",
        "tests/test_env.py::test_an_episode_does_not_depend_on_the_episodes_before",
    ),
    (
        "the actuation latency delays the action",
        "pour_gym/env.py",
        "            world.step(self._actions.popleft() * self.max_wrist_speed)",
        "            self._actions.popleft(); world.step(a * self.max_wrist_speed)",
        "tests/test_env.py::test_latency_zero_is_no_delay_and_delays_shift_the_readings",
    ),
    (
        "an overflow is -10",
        "pour_gym/task.py",
        "FAILURE_REWARD = -10.0",
        "FAILURE_REWARD = -5.0",
        "tests/test_env.py::test_reward_terms_success_and_episode_ends",
    ),
    (
        "episodes are cut at 600 steps",
        "pour_gym/__init__.py",
        "    max_episode_steps=600,",
        "    max_episode_steps=700,",
        "tests/test_env.py::test_large_spill_ends_and_wrist_limit_and_time_limit",
    ),
    (
        "sensor dropout drops frames",
        "pour_gym/sensing/height.py",
        "        if self.dropout and rng.random() < self.dropout:",
        "        if False:",
        "tests/test_env.py::test_env_arguments_act",
    ),
    (
        "a user's Liquid is used, not a catalog one",
        "pour_gym/world/catalog.py",
        "    if isinstance(liquid, Liquid):\n        return liquid",
        "    if isinstance(liquid, Liquid):\n        return LIQUIDS['water']",
        "tests/test_env.py::test_a_custom_cup_and_liquid_pour_and_are_seen",
    ),
    (
        "cup capacity is the frustum volume",
        "pour_gym/world/geometry.py",
        "rs[:-1] ** 2 + rs[:-1] * rs[1:] + rs[1:] ** 2",
        "rs[:-1] ** 2 + rs[:-1] * rs[:-1] + rs[1:] ** 2",
        "tests/test_geometry.py::test_capacity_is_the_closed_form_frustum_volume",
    ),
    (
        "a comparison shows the other run's shift",
        "pour_gym/commands/evaluate/report.py",
        'f"B {eb.mean():.2f} mm; mean signed A {sa.mean():+.2f}, B {sb.mean():+.2f} mm; "',
        'f"B {eb.mean():.2f} mm; mean signed A {sa.mean():+.2f}, B {sa.mean():+.2f} mm; "',
        "tests/test_evaluate.py::test_report_rebuilds_summary_and_figures",
    ),
    (
        "the stream takes time to fall (after-flow)",
        "pour_gym/liquid/flow_kernels.py",
        "        V[i, 2] -= G * dt",
        "        V[i, 2] -= 50.0 * G * dt",
        "tests/test_flow.py::test_pouring_behaviour",
    ),
    (
        "a pour's duration follows the control rate",
        "pour_gym/commands/evaluate/runner.py",
        '        "duration_s": round(steps * dt, 2),',
        '        "duration_s": round(steps * 0.1, 2),',
        "tests/test_evaluate.py::test_pour_duration_is_steps_times_the_control_period",
    ),
    (
        "the depth observation is the whole crop",
        "pour_gym/env.py",
        "                sensing.whole_crop = self.observe_depth",
        "                sensing.whole_crop = False",
        "tests/test_env.py::test_depth_observation",
    ),
    (
        "a pour is seeded (the same rows from 1 or 2 workers)",
        "pour_gym/commands/evaluate/runner.py",
        "    obs, info = env.reset(seed=spec.seed)",
        "    obs, info = env.reset(seed=None)",
        "tests/test_evaluate.py::test_evaluate_flow_cli_same_rows_with_one_and_two_workers",
    ),
    (
        "a row cut short by a kill is not resumed",
        "pour_gym/commands/evaluate/runner.py",
        "            if None in r.values() or None in r:\n                continue",
        "            pass",
        "tests/test_evaluate.py::test_interrupted_run_resumes_to_the_same_rows",
    ),
    (
        "the bench prints the pour it ran",
        "pour_gym/commands/bench.py",
        "{r['volume_ml']:.0f} ml water, small_opening bottle",
        "400 ml water, small_opening bottle",
        "tests/test_bench.py",
    ),
    (
        "the solver's pairs are every close pair once",
        "pour_gym/liquid/pbf_kernels.py",
        "        z1 = min(cz + 1, nz - 1)",
        "        z1 = min(cz, nz - 1)",
        "tests/test_liquid.py -k solver_pairs",
    ),
    (
        "a pair's terms drop out of the solver beyond the kernel's reach",
        "pour_gym/liquid/pbf_kernels.py",
        "        ok = (r2 < h2) & (r2 >= 1e-24)",
        "        ok = r2 >= 1e-24",
        "tests/test_liquid.py -k pair_terms",
    ),
    (
        "the iterations' wall-test skip changes nothing",
        "pour_gym/liquid/pbf_kernels.py",
        "            if ex * ex + ey * ey + ez * ez < margin2:",
        "            if True:",
        "tests/test_liquid.py -k wall_test_skip",
    ),
    (
        "the wall-test skip of one container still tests the other",
        "pour_gym/liquid/pbf_kernels.py",
        "                skip = fars[i]",
        "                skip = 3",
        "tests/test_liquid.py -k wall_test_skip",
    ),
    (
        "a particle's own share of its pairs' density reaches it",
        "pour_gym/liquid/pbf_kernels.py",
        "            rho_acc[i] = rho_i",
        "            rho_acc[i] = rho_acc[i]",
        "tests/test_liquid.py",
    ),
    (
        "the device model kept per window is redone where a pixel changed",
        "pour_gym/sensing/raycast.py",
        "                and inv == q[5]",
        "                or inv == q[5]",
        "tests/test_sensing.py -k kept_per_window",
    ),
    (
        "the refracted ray leaves the wall where a bisection finds it",
        "pour_gym/sensing/liquid_kernels.py",
        "                    best = r",
        "                    best = r * 1.001",
        "tests/test_sensing.py -k wall_hit",
    ),
    (
        "the paper's controller never turns back before the target",
        "agents/p_controller.py",
        "        return self.kp * remaining",
        "        return self.kp * remaining - 0.01 * rate",
        "tests/test_agents.py -k never_turns_back",
    ),
    (
        "the latency is the smallest within one standard error of +2 mm",
        "pour_gym/commands/tune.py",
        '        if abs(r["opaque_signed_mm"] - PAPER_OPAQUE_OVERPOUR_MM) '
        '<= r["opaque_signed_se_mm"]:',
        "        if False:",
        "tests/test_agents.py -k latency_choice",
    ),
    (
        "tuning ranks gains that crawl after the ones within the pour time",
        "pour_gym/commands/tune.py",
        "        scores.items(), key=lambda kv: "
        "(mean_time[kv[0]] > MAX_MEAN_POUR_S, np.mean(kv[1]))",
        "        scores.items(), key=lambda kv: np.mean(kv[1])",
        "tests/test_agents.py -k slow_gains",
    ),
    (
        "the residual agent adds its correction to the base's action",
        "agents/residual.py",
        "        act = np.clip(base + self.scale * corr, -1.0, 1.0)",
        "        act = np.clip(self.scale * corr, -1.0, 1.0)",
        "tests/test_residual.py -k scale_and_clips",
    ),
    (
        "the residual wrapper commands base + correction",
        "agents/residual.py",
        "    return np.clip(base.reshape(-1) + scale * a, -1.0, 1.0).astype(np.float32)",
        "    return np.clip(scale * a, -1.0, 1.0).astype(np.float32)",
        "tests/test_residual.py -k exactly_as_the_baseline",
    ),
    (
        "time_weight reweights the time term only",
        "agents/residual.py",
        '        reward = float(reward) - (1.0 - self.time_weight) * float(info["reward_time"])',
        "        reward = float(reward) * self.time_weight",
        "tests/test_residual.py -k time_weight",
    ),
    (
        "the critic warm-up freezes the policy",
        "agents/training/callbacks.py",
        "                p.requires_grad_(trainable)",
        "                p.requires_grad_(True)",
        "tests/test_train.py -k critic_warmup",
    ),
    (
        "the target offset moves the baseline's remaining height",
        "agents/residual.py",
        '    out[:, OBS_INDEX["remaining_height"]] -= delta',
        '    out[:, OBS_INDEX["remaining_height"]] -= 0.0',
        "tests/test_residual.py -k target_offset",
    ),
    (
        "a grown policy keeps its start's output layer",
        "agents/training/start.py",
        "            mine[key][tuple(index)] = value",
        "            mine[key][tuple(index)] = 0.0 * value",
        "tests/test_train.py -k grows",
    ),
    (
        "the solver applies a pair's terms to both particles",
        "pour_gym/liquid/pbf_kernels.py",
        "    acc[j, 0] -= x",
        "    acc[j, 0] += 0.0 * x",
        "tests/test_pouring.py tests/test_liquid.py",
    ),
    (
        "the offset is the residual action's last entry",
        "agents/residual.py",
        "    return target_offset_mm * np.clip(res[:, -1], -1.0, 1.0)",
        "    return target_offset_mm * np.clip(res[:, 0], -1.0, 1.0)",
        "tests/test_residual.py -k target_offset",
    ),
    (
        "--init refuses a start of other actions",
        "agents/training/spec.py",
        "        if mine[: len(start_actions)] != start_actions:",
        "        if False:",
        "tests/test_train.py -k grows",
    ),
    (
        "the actor never sees the privileged entries",
        "agents/training/asymmetric.py",
        "        mask[:actor_inputs] = 1.0",
        "        mask[:] = 1.0",
        "tests/test_asymmetric.py::test_asymmetric_training_ships_an_actor_that_never_sees_the_state",
    ),
    (
        "the privileged remaining height is the true one",
        "agents/training/privileged.py",
        '        "true_remaining_mm": float(info["target_height_mm"]) - h,',
        '        "true_remaining_mm": float(info["target_height_mm"])'
        ' - float(info["estimated_height_mm"]),',
        "tests/test_asymmetric.py::test_privileged_entries_are_the_simulation_state",
    ),
    (
        "--keep-obs-stats keeps the start's statistics",
        "agents/training/start.py",
        "        venv.training = not spec.keep_obs_stats",
        "        venv.training = True",
        "tests/test_asymmetric.py::"
        "test_a_run_from_an_asymmetric_policy_keeps_its_critic_and_its_statistics",
    ),
    (
        "a run from an asymmetric policy keeps its critic",
        "agents/loader.py",
        "    if n_in is not None and not whole:",
        "    if n_in is not None:",
        "tests/test_asymmetric.py::"
        "test_a_run_from_an_asymmetric_policy_keeps_its_critic_and_its_statistics",
    ),
    (
        "the rate cascade's floor on its desired rise rate",
        "agents/p_controller.py",
        "    desired = max(min(kh * remaining, max_rate_mm_s), min_rate_mm_s)",
        "    desired = min(kh * remaining, max_rate_mm_s)",
        "tests/test_agents.py::test_rate_floor_keeps_the_cascade_pouring_up_to_the_stop",
    ),
    (
        "the flow liquid's viscosity slows olive oil under a rising tilt",
        "pour_gym/liquid/flow.py",
        "        self._phi = 1.0 / (1.0 + cfg.viscous_drag * max(nu / NU_WATER - 1.0, 0.0))",
        "        self._phi = 1.0",
        "tests/test_flow.py -k rising_tilt",
    ),
    (
        "the bottle's pixel box holds every pixel whose ray can meet it",
        "pour_gym/sensing/raycast.py",
        "        bz = bound[2] if c & 4 else bound[1]",
        "        bz = bound[2]",
        "tests/test_sensing.py -k pixel_box",
    ),
    (
        "the volumes kept per state are forgotten when the state changes",
        "pour_gym/liquid/base.py",
        "        self._volumes_now = None",
        "        pass",
        "tests/test_liquid.py -k kept_per_step",
    ),
    (
        "the cup's height kept is that of the volume asked",
        "pour_gym/liquid/base.py",
        "        if cup_ml != self._height_of[0]:",
        "        if self._height_of[0] < 0.0:",
        "tests/test_liquid.py -k kept_per_step",
    ),
    (
        "lockstep waits for the slower env",
        "pour_gym/commands/bench.py",
        "    return float((a.sum() + b.sum()) / np.maximum(a, b).sum())",
        "    return float((a.sum() + b.sum()) / np.minimum(a, b).sum())",
        "tests/test_bench.py -k lockstep",
    ),
    (
        "a randomised discharge coefficient sets the flow model's",
        "pour_gym/env.py",
        '            cd = f.discharge * ph.get("discharge_scale", 1.0)',
        "            cd = f.discharge",
        "tests/test_randomize.py -k higher_discharge",
    ),
    (
        "a randomised camera pitch turns the camera",
        "pour_gym/randomize.py",
        "    fwd = _turn(fwd, rot[:, 0], math.radians(pitch_deg))",
        "    fwd = _turn(fwd, rot[:, 0], 0.0)",
        "tests/test_randomize.py -k camera_tilt",
    ),
    (
        "the device's depth bias is added to its depths",
        "pour_gym/sensing/camera.py",
        "            raycast.systematic_error(depth, self.depth_scale, self.depth_bias)",
        "            raycast.systematic_error(depth, self.depth_scale, 0.0)",
        "tests/test_randomize.py -k depth_bias",
    ),
    (
        "a randomised sensing latency delays the readings",
        "pour_gym/env.py",
        "            latency_steps=int(round(latency / dt)),",
        "            latency_steps=self._sense_lag,",
        "tests/test_randomize.py -k longer_sensing_latency",
    ),
    (
        "a late frame's reading reaches the agent a step later",
        "pour_gym/sensing/height.py",
        "            lag += 1",
        "            lag += 0",
        "tests/test_randomize.py -k jitter",
    ),
    (
        "a randomised evaluation draws the physics of the pour's seed",
        "pour_gym/commands/evaluate/runner.py",
        "    obs, info = env.reset(seed=spec.seed)",
        "    obs, info = env.reset()",
        "tests/test_randomize.py -k same_draws_and_resumes",
    ),
    (
        "every chunk of the solver's order holds its share of the particles",
        "pour_gym/liquid/pbf_kernels.py",
        "    bounds[k] = n_act",
        "    bounds[k] = bounds[k - 1]",
        "tests/test_liquid.py -k two_threads",
    ),
    (
        "POUR_GYM_THREADS sets the solver's threads",
        "pour_gym/liquid/particles.py",
        "    return int(text)",
        "    return 1",
        "tests/test_liquid.py -k two_threads",
    ),
    (
        "a drawn task that lands on a pair of the grid's values is redrawn",
        "pour_gym/task.py",
        "            if feasible(c, float(v), float(t), pre) and not is_grid_pair(v, t):",
        "            if feasible(c, float(v), float(t), pre):",
        "tests/test_env.py -k grid_pair_is_redrawn",
    ),
    (
        "the anticipating stop keeps its margin (the text cup's known bias)",
        "agents/p_controller.py",
        "        return lead_stop(remaining, rate, self.stop_margin_mm, self.lead_s)",
        "        return lead_stop(remaining, rate, self.stop_margin_mm - 3.0, self.lead_s)",
        "tests/test_agents.py -k text_cup",
    ),
    (
        "numba's cache saves under the lock",
        "pour_gym/numba_cache.py",
        "        with _locked(self._index_path):",
        "        with contextlib.nullcontext():",
        "tests/test_numba_cache.py",
    ),
    (
        "a locked cache load returns what the entry holds",
        "pour_gym/numba_cache.py",
        "            return method(self, *args, **kwargs)",
        "            return None if method.__name__ == 'load' else method(self, *args, **kwargs)",
        "tests/test_numba_cache.py",
    ),
    (
        "the discharge draw scales the opening's discharge (its sign)",
        "pour_gym/env.py",
        '            cd = f.discharge * ph.get("discharge_scale", 1.0)',
        '            cd = f.discharge / ph.get("discharge_scale", 1.0)',
        "tests/test_randomize.py -k physics_says",
    ),
    (
        "the wrist acceleration draw is the wrist's limit",
        "pour_gym/env.py",
        '            wrist=replace(cfg.wrist, max_accel=ph.get("max_accel", cfg.wrist.max_accel)),',
        "            wrist=replace(cfg.wrist, max_accel=10.0 - ph.get('max_accel', 5.0) + 5.0),",
        "tests/test_randomize.py -k physics_says",
    ),
    (
        "the flow liquid's fitted crater is closer to the particles' surface than a flat one",
        "pour_gym/liquid/flow.py",
        '            kw["crater"] = CraterConfig(**{k: float(data["crater"][k]) for k in names})',
        '            kw["crater"] = CraterConfig(**{k: float(data["crater"][k]) for k in names})'
        '\n            kw["crater"].__dict__["gain"] *= 3.0',
        "tests/test_surface.py -k crater_holds",
    ),
    (
        "in a DAgger round the student acts",
        "agents/training/distill.py",
        "            a = label if student is None else float(student(x))",
        "            a = label",
        "tests/test_distill.py -k labels_are",
    ),
    (
        "a DAgger label is the teacher's action",
        "agents/training/distill.py",
        "            labels.append(label)",
        "            labels.append(label if student is None else float(student(x)))",
        "tests/test_distill.py -k labels_are",
    ),
    (
        "a resumed distillation keeps its settings",
        "agents/training/distill.py",
        "        changed = [k for k, v in asdict(saved).items()"
        ' if k != "rounds" and asdict(cfg)[k] != v]',
        "        changed = []",
        "tests/test_distill.py -k resumes",
    ),
    (
        "the teacher's remaining height is the target's",
        "agents/teacher.py",
        '        remaining = float(info["target_height_mm"]) - committed',
        '        remaining = float(info["target_height_mm"]) + 3.0 - committed',
        "tests/test_distill.py -k camera_is_blind",
    ),
    (
        "a resumed distillation on the command line starts from the run's settings",
        "pour_gym/commands/cli/distill.py",
        "    base = saved_config(args.out) if args.resume else DistillConfig()",
        "    base = DistillConfig()",
        "tests/test_distill.py -k keeps_the_runs",
    ),
    (
        "the history agent restarts an env's history where its episode starts",
        "agents/memory.py",
        "            starts |= np.asarray(episode_start, bool).reshape(-1)",
        "            starts |= False",
        "tests/test_distill.py -k restarts",
    ),
    (
        "a run folder loads its chosen checkpoint first",
        "agents/loader.py",
        '        cands = [path / "best_model.zip", path / "model.zip"]',
        '        cands = [path / "model.zip", path / "best_model.zip"]',
        "tests/test_agents.py -k chosen_checkpoint",
    ),
    (
        "the shipped end-to-end policy is the checkpoint its run names",
        "agents/loader.py",
        '    "ppo": SHIPPED_PPO,',
        '    "ppo": SHIPPED_RESIDUAL,',
        "tests/test_agents.py -k shipped_policy_is_end_to_end",
    ),
    (
        "a resumed benchmark with other settings is refused",
        "pour_gym/commands/benchmark.py",
        "        if diff:",
        "        if False:",
        "tests/test_algos.py -k benchmark_on_a_tiny_budget",
    ),
    (
        "a Ray vector env that fails to start shuts its Ray down",
        "agents/training/ray_vec_env.py",
        "        except BaseException:\n            self._shutdown()",
        "        except BaseException:\n            pass",
        "tests/test_train.py -k failing_to_build",
    ),
    (
        "the shared client takes up the joint's state of the scene that uses it",
        "pour_gym/world/scene.py",
        "p.resetJointState(w, 0, self._angle, self._velocity, physicsClientId=c)",
        "p.resetJointState(w, 0, 0.0, 0.0, physicsClientId=c)",
        "tests/test_world.py -k velocity_motor",
    ),
    (
        "a scene renders its own bodies, not the last scene's",
        "pour_gym/world/scene.py",
        "if self._owner is None or self._owner() is not scene:",
        "if self._owner is None:",
        "tests/test_world.py -k own_bodies",
    ),
    (
        "a missing fitted-constants file is an error",
        "pour_gym/liquid/flow.py",
        "            raise FileNotFoundError(\n                f\"the flow liquid's fitted",
        "            return cls(**overrides)\n            raise FileNotFoundError(\n"
        "                f\"the flow liquid's fitted",
        "tests/test_flow.py -k missing_fitted",
    ),
    (
        "the shipped test grid is its own file",
        "pour_gym/commands/evaluate/grid.py",
        'GRIDS = {"paper": GRID_FILE, "test": "test_grid.yml"}',
        'GRIDS = {"paper": GRID_FILE, "test": GRID_FILE}',
        "tests/test_evaluate.py -k test_grid",
    ),
]


def _commit(root: Path) -> str:
    """The commit the checks ran at, with ``+changes`` when the tree differed from it."""
    head = subprocess.run(
        ["git", "rev-parse", "--short=12", "HEAD"], cwd=root, capture_output=True, text=True
    ).stdout.strip()
    dirty = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=no"],
        cwd=root,
        capture_output=True,
        text=True,
    ).stdout.strip()
    return (head or "unknown") + (" +changes" if dirty else "")


def _selected(nodeid: str, target: str) -> bool:
    """Whether a failed test's node id is the one a break names (``FILE``, ``FILE::TEST``,
    ``FILE::TEST[param]``, or ``FILE -k EXPR``, whose selection pytest has already made)."""
    path = target.split()[0]
    if "::" not in path:
        return nodeid.split("::")[0] == path
    return nodeid == path or nodeid.startswith(path + "[")


def verdict(returncode: int, junit: Path, target: str) -> str:
    """A break's verdict from pytest's exit code and its JUnit XML report.

    ``caught``: pytest exited 1 and a test the break names failed on an assertion (an
    ``AssertionError``, ``pytest.fail``, a ``pytest.raises`` that did not raise, a strict
    xfail that passed). ``MISSED``: the named tests passed. Anything else is an error, named:
    the tests could not be collected or run, none was selected, or the broken code crashed
    a test with another exception (a test that fails by crashing does not show that it checks
    the behaviour).
    """
    import xml.etree.ElementTree as ET

    if returncode == 0:
        return "MISSED"
    if returncode == 5:
        return "error: no tests collected"
    if returncode != 1:
        return f"error: pytest exit {returncode} (collection, usage or internal error)"
    try:
        cases = ET.parse(junit).getroot().iter("testcase")
    except (ET.ParseError, FileNotFoundError):
        return "error: no test report"
    crashed = []
    for case in cases:
        # JUnit's classname is the module's dotted path with the class, name the test's.
        file = case.get("file") or case.get("classname", "").replace(".", "/") + ".py"
        nodeid = f"{file}::{case.get('name')}"
        for fail in case.findall("failure"):
            if not _selected(nodeid, target):
                continue
            # The report's last line is ``path:line: ExceptionType``.
            lines = (fail.text or "").strip().splitlines() or [""]
            kind = lines[-1].rsplit(": ", 1)[-1]
            if kind in ("AssertionError", "Failed") or fail.get("message", "").startswith(
                "[XPASS(strict)]"
            ):
                return "caught"
            crashed.append(kind[:80])
        if case.find("error") is not None:
            crashed.append("error in setup or teardown")
    if crashed:
        return f"error: crashed ({crashed[0]})"
    return "error: no named test failed"


def run(
    breaks: list[tuple[str, str, str, str, str]] | None = None,
    only: list[str] | None = None,
    root: Path = ROOT,
) -> list[tuple[str, str, str, float, str]]:
    """Apply each break in turn, run its test, restore the file.

    Args:
        breaks: ``(name, file, code, broken code, test)`` entries (default: :data:`BREAKS`).
        only: run only breaks whose name contains one of these.
        root: the tree the files and tests are relative to.

    Returns:
        ``(name, test, verdict, seconds, change)`` per break run; the verdict is ``caught``,
        ``MISSED`` or ``error: ...`` (see :func:`verdict`).
    """
    import tempfile

    results = []
    for name, rel, code, broken, test in BREAKS if breaks is None else breaks:
        if only and not any(o in name for o in only):
            continue
        path = root / rel
        text = path.read_text()
        change = f"{rel}: `{' '.join(code.split())}` -> `{' '.join(broken.split())}`"
        if text.count(code) != 1:
            results.append((name, test, f"error: code not found once in {rel}", 0.0, change))
            continue
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            junit = Path(tmp) / "report.xml"
            try:
                path.write_text(text.replace(code, broken))
                proc = subprocess.run(
                    [
                        sys.executable,
                        "-m",
                        "pytest",
                        "-q",
                        "-x",
                        "-p",
                        "no:cacheprovider",
                        "-o",
                        "junit_family=xunit1",
                        f"--junitxml={junit}",
                        *test.split(),
                    ],
                    cwd=root,
                    capture_output=True,
                    text=True,
                    timeout=900,
                )
                result = verdict(proc.returncode, junit, test)
            finally:
                path.write_text(text)
        results.append((name, test, result, time.perf_counter() - t0, change))
        print(f"{result:7s} {name}  ({test}, {results[-1][3]:.0f} s)", flush=True)
    return results


HEADER = (
    "# Break checks\n\nWritten by `python tests/break_checks.py --out docs/break_checks.md` at "
    "commit {commit}: each row changes one line of the code and runs the test that guards it. "
    "*caught*: the test failed on an assertion; *MISSED*: it passed; *error*: it could not run "
    "or crashed.\n\n"
)


def table(results) -> str:
    """The markdown table of :func:`run`'s results."""
    rows = ["| behaviour broken | the break | test | result |", "|---|---|---|---|"]
    rows += [f"| {n} | {c.replace('|', '/')} | `{t}` | {v} |" for n, t, v, _, c in results]
    return "\n".join(rows)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", help="breaks whose name contains any of these")
    ap.add_argument("--out", help="write the table (markdown) here; with --only, its rows only")
    args = ap.parse_args()
    commit = _commit(ROOT)
    results = run(only=args.only)
    text = table(results)
    print(text)
    if args.out:
        Path(args.out).write_text(HEADER.format(commit=commit) + text + "\n")
    errors = [r for r in results if r[2].startswith("error")]
    missed = [r for r in results if r[2] == "MISSED"]
    print(
        f"{len(results) - len(errors) - len(missed)} caught, {len(missed)} missed, "
        f"{len(errors)} errors"
    )
    return 0 if not errors and not missed else 1


if __name__ == "__main__":
    sys.exit(main())
