"""Pour-v1: pour a liquid from a wrist-held bottle into a cup to a target height."""

from __future__ import annotations

import warnings
from collections import deque
from contextlib import contextmanager
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pour_gym import randomize as rnd
from pour_gym.liquid.flow import FlowConfig
from pour_gym.liquid.particles import PBFConfig
from pour_gym.sensing.camera import CameraConfig, DeviceError
from pour_gym.sensing.height import HeightReading, HeightSensing
from pour_gym.sim.view import SideView
from pour_gym.sim.world import PourWorld, WorldConfig
from pour_gym.task import REWARD_TERMS, TASK_KEYS, PourScore, Scoring, Task, sample_task
from pour_gym.world.catalog import get_cup, get_liquid
from pour_gym.world.scene import WristConfig

#: (name, unit, low, high) of each observation entry.
OBS_SPEC = (
    ("estimated_height", "mm", -50.0, 200.0),
    ("estimated_rate", "mm/s", -500.0, 500.0),
    ("target_height", "mm", 0.0, 200.0),
    ("remaining_height", "mm", -250.0, 250.0),
    ("wrist_angle", "rad", -0.5, 3.0),
    ("wrist_velocity", "rad/s", -5.0, 5.0),
    ("measurement_valid", "0/1", 0.0, 1.0),
    ("measurement_age", "s", 0.0, 60.0),
    ("transparent", "0/1", 0.0, 1.0),
)
#: Index of each observation entry by name (``obs[OBS_INDEX["remaining_height"]]``).
OBS_INDEX = {name: i for i, (name, *_rest) in enumerate(OBS_SPEC)}
OBS_LOW = np.array([s[2] for s in OBS_SPEC], np.float32)
OBS_HIGH = np.array([s[3] for s in OBS_SPEC], np.float32)
#: The observation rungs (``obs_mode``): what the camera and filter give, or the simulator's
#: true state (for learners that isolate control from perception; never a default).
OBS_MODES = ("camera", "state")
#: The sensing result of a step when the camera is off (``camera=False``): nothing measured.
NO_READING = HeightReading(None, None, float("nan"), float("nan"), False, float("nan"))
#: The state rung's extra entry after the 9 above (its entries 0 and 1 are then the true
#: height and rate, 6 and 7 always 1 and 0).
STATE_EXTRA = (("in_flight_ml", "ml", 0.0, 1000.0),)
#: An entry of the action history (``obs_action_history``), oldest first.
ACTION_ENTRY = ("action", "1", -1.0, 1.0)
#: The time-left entry (``obs_time_left``): seconds until the time limit truncates.
TIME_LEFT_ENTRY = ("time_left", "s", 0.0, 3600.0)
#: The registration's time limit (``max_episode_steps``), steps.
DEFAULT_MAX_EPISODE_STEPS = 600
#: The reset option of a tilted start (training curricula only, never evaluation), rad.
START_ANGLE_KEY = "wrist_angle_rad"
START_ANGLE_MAX = 1.2  # below every bottle's stream onset (1.3-1.6 rad)


def obs_spec(
    obs_mode: str = "camera", obs_action_history: int = 0, obs_time_left: bool = False
) -> tuple[tuple[str, str, float, float], ...]:
    """(name, unit, low, high) of each entry of the state vector under these env options."""
    spec = OBS_SPEC + (STATE_EXTRA if obs_mode == "state" else ())
    actions = tuple((f"action_t-{k}", *ACTION_ENTRY[1:]) for k in range(obs_action_history, 0, -1))
    return spec + actions + ((TIME_LEFT_ENTRY,) if obs_time_left else ())


DEPTH_SIZE = 64
RENDER_VIEWS = ("side", "camera")
#: Default loop delays of the simulated robot, s (see the class docstring), calibrated by
#: ``pour-gym tune --calibrate-latency`` (``pour_gym/data/latency.yml``): the smallest sensing
#: latency at which the paper's controller, tuned at it, over-pours opaque liquids by the paper's
#: ~2 mm (Sec. 4.1) within the tuning pours' resolution.
SENSING_LATENCY_S = 0.3
ACTUATION_LATENCY_S = 0.1


def _check_observation(
    obs_mode, obs_action_history, time_limit_steps, camera, observe_depth, render_view
) -> None:
    """Refuse observation arguments outside their values, naming the valid ones.

    Raises:
        ValueError: one line on the first bad argument.
    """
    if obs_mode not in OBS_MODES:
        raise ValueError(f"obs_mode must be one of {', '.join(OBS_MODES)}, got {obs_mode!r}")
    if not camera and (obs_mode != "state" or observe_depth or render_view == "camera"):
        raise ValueError(
            "camera=False needs obs_mode='state' (the camera rung observes the camera), "
            "observe_depth=False and render_view='side'"
        )
    if not (isinstance(obs_action_history, int | np.integer) and 0 <= obs_action_history <= 100):
        raise ValueError(
            f"obs_action_history must be a whole number in [0, 100], got {obs_action_history!r}"
        )
    if not (isinstance(time_limit_steps, int | np.integer) and time_limit_steps >= 1):
        raise ValueError(f"time_limit_steps must be a whole number >= 1, got {time_limit_steps!r}")


class PourEnv(gym.Env):
    """Pour a liquid from a bottle into a cup to a target height, seen by an RGB-D camera.

    ## Description
    A wrist holds a bottle beside a cup on a table (Do & Burgard, *Accurate Pouring with an
    Autonomous Robot Using an RGB-D Camera*). The agent sets the wrist's angular velocity. The
    liquid is a particle fluid (Position Based Fluids), or with ``liquid_model="flow"`` a
    reduced-order model fitted to it. The agent does not see the liquid's true
    height: it gets the height a simulated structured-light camera and the paper's perception
    pipeline estimate, filtered by a Kalman filter. Transparent liquids refract, so the camera
    sees them far lower than they are; Eq. 1 of the paper corrects that approximately.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: the wrist angular velocity as a fraction of
    ``max_wrist_speed`` (default 1.0 rad/s). Positive tilts the bottle toward pouring. The
    commanded speed ramps at most ``WristConfig.max_accel`` (5 rad/s^2); the joint stops at
    0 rad (upright) and 2.4 rad.

    ## Observation Space
    ``Box(float32, (9,))`` of what the real robot knows:

    | index | name               | unit  | low  | high | meaning                                  |
    |-------|--------------------|-------|------|------|------------------------------------------|
    | 0     | estimated_height   | mm    | -50  | 200  | Kalman-filtered liquid height in the cup |
    | 1     | estimated_rate     | mm/s  | -500 | 500  | Kalman-filtered rate of that height      |
    | 2     | target_height      | mm    | 0    | 200  | target height above the cup's floor      |
    | 3     | remaining_height   | mm    | -250 | 250  | target minus estimated height            |
    | 4     | wrist_angle        | rad   | -0.5 | 3.0  | 0 upright, positive toward pouring       |
    | 5     | wrist_velocity     | rad/s | -5   | 5    | measured joint velocity                  |
    | 6     | measurement_valid  | 0/1   | 0    | 1    | this frame yielded a height              |
    | 7     | measurement_age    | s     | 0    | 60   | time since the last valid height         |
    | 8     | transparent        | 0/1   | 0    | 1    | the liquid's optical class               |

    Options append entries to this vector, in this order (each off by default):

    * ``obs_mode="state"``: the simulator's true state instead of the camera's (entries 0 and 1
      the true height, mm, and its rate over the last control step, mm/s; 6 and 7 always 1 and
      0), and ``in_flight_ml`` (ml, 0-1000): the liquid between bottle and cup. A rung for
      learners that isolate control from perception (as ManiSkill's and Isaac Lab's state
      observations); every result says which rung it used.
    * ``obs_action_history=K``: ``action_t-K`` .. ``action_t-1`` (-1-1): the last K actions
      given, oldest first (0 before the first), which the loop delays have not all acted on
      yet.
    * ``obs_time_left=True``: ``time_left`` (s, 0-3600): the time until the time limit
      truncates (``time_limit_steps``, default the registration's 600 steps), falling by one
      control period each step.

    With K covering the loop delays (the actuation's and the sensing's: 0.1 + 0.3 s = 4 steps
    at 10 Hz by default) and the time left, the observation holds what the delays and the
    time limit hide from the current frame (the filter's state aside).
    ``pour_gym.env.obs_spec(obs_mode, obs_action_history, obs_time_left)`` lists the entries.

    With ``observe_depth=True`` the observation is a ``Dict`` with ``"state"`` (the above) and
    ``"depth"``: the depth crop around the cup, nearest-resampled to 64x64, float32 metres
    (0 = invalid).

    ## Rewards
    Dense; every term is in ``info``:

    * ``reward_progress``: decrease of |true height - target| this step, per 10 mm;
    * ``reward_precision``: increase of 10 exp(-|true height - target| / 1 mm) this step (an
      episode's sum is 10 exp(-|final error| / 1 mm) less its start value, ~0);
    * ``reward_spill``: -0.2 per ml newly spilled;
    * ``reward_time``: -0.01 per step;
    * ``reward_terminal``: when the pour ends, +10 (1 - |error| / (2 tolerance)) if positive,
      and -10 on overflow or large spill.

    The true height (cup volume through the cup's height function) is used only to score. The
    constants live in :mod:`pour_gym.task` (``PourScore``).

    ## Starting State
    The bottle upright and at rest holding ``initial_volume_ml``; the cup holding
    ``initial_cup_height_mm``. Unset task arguments are drawn per reset from the paper's ranges
    with the env's ``np_random``: volume uniform in 200-500 ml (1 ml steps) and target in
    20-70 mm (0.1 mm steps) with volume >= target volume + 100 ml, never a pair of the paper's
    grid values (50 ml and 10 mm steps: the evaluation grid stays held out from training);
    liquid, bottle and cup uniform over the catalogs.

    ## Episode End
    Terminated when the pour is over (the bottle has poured, is back upright and no liquid is
    in flight for 0.5 s, the state the paper measured with a ruler), on overflow (cup 98 % full)
    or on a spill above ``max_spill_end_ml``. Truncated by the time limit of the registration
    (600 steps = 60 s at 10 Hz). ``is_success``: terminated with |true - target| <=
    ``success_tolerance_mm`` and spill <= ``max_spill_ml``.

    ## Arguments
    * ``liquid``: water | carbonated_water | olive_oil | milk | orange_juice | None (sampled).
    * ``bottle``: small_opening | wide_opening | None. ``cup``: blue | text | patterned | None.
    * ``initial_volume_ml``, ``target_height_mm``: float or None (sampled).
    * ``initial_cup_height_mm``: pre-fill, mm (default 0; None: drawn per reset, empty or, with
      probability 1/2, uniform in the paper's 10-30 mm).
    * ``control_hz``: control rate, Hz (default 10).
    * ``render_mode``: None | "rgb_array". ``render_view``: "side" (default: the scene from the
      side with the liquid drawn, 320x320) | "camera" (the RGB-D camera's 640x480 colour view).
    * ``max_wrist_speed``: rad/s at action 1 (default 1.0).
    * ``success_tolerance_mm`` (5), ``max_spill_ml`` (5), ``max_spill_end_ml`` (50).
    * ``sensor_dropout``: probability that a control step's frame yields no measurement; the
      filter then only predicts (default 0).
    * ``sensing_latency_s``: time from a frame's capture to its height reaching the agent, s,
      rounded to whole control steps (camera, point cloud processing, filter); counted in
      ``measurement_age``. ``actuation_latency_s``: time from an action to the wrist acting on
      it, s, rounded to whole control steps (the arm's command path). 0 turns either off.
      Defaults 0.3 s and 0.1 s: the paper's robot, calibrated to its ~2 mm opaque over-pour
      (``pour_gym/data/latency.yml``; with no delay the liquid still falling when the wrist
      turns back over-pours by ~1.2 mm, unseen: the thinning stream is lost to the camera).
    * ``observe_depth``: add the depth crop to the observation (default False).
    * ``particle_spacing``: liquid resolution, m (default 0.005).
    * ``liquid_model``: ``"particles"`` (default: Position Based Fluids, ~10 env steps/s on
      one core) or ``"flow"`` (reduced-order tank-and-stream liquid fitted to the particles,
      ~1000 env steps/s, for fast training; see :mod:`pour_gym.liquid.flow`). With
      ``POUR_GYM_THREADS=2`` in the environment before pour_gym is imported, the particle
      liquid's solver runs on 2 threads (1.2-1.4x on 2 cores; other bits, the same physics).

    * ``randomize``: ``False`` (default: the nominal plant, every episode alike), ``True``
      (every parameter of the liquid model drawn per reset over its default range) or
      ``{name: [low, high], ...}`` (those drawn, the others nominal): the liquid (discharge,
      viscosity, wall shear, the bottle's actual volume), the robot (latencies and a per-step
      jitter, the wrist's acceleration limit), the sensor (camera pose, depth bias and scale,
      noise level, frame dropout) and the cup (depth and flare, the floor kept). The names,
      units and ranges are tabled in ``docs/env.md`` (:data:`pour_gym.randomize.PARAMS`); a
      drawn latency or dropout replaces its argument. Draws come from the env's ``np_random``
      (the same seed, the same plant); ``info["physics"]`` holds the episode's values (empty
      without randomisation). An unknown name, a name the liquid model lacks, low > high or a
      range outside the physical limits is a ``ValueError`` naming the valid values.

    * ``obs_mode``: ``"camera"`` (default) | ``"state"``; ``obs_action_history``: whole number
      0-100 (default 0); ``obs_time_left``: bool (default False); see the Observation Space.
      ``time_limit_steps``: the time limit ``time_left`` counts down to (default 600, the
      registration's; the env does not truncate itself: give ``gym.make`` the same
      ``max_episode_steps``).
    * ``camera``: bool (default True). False, with ``obs_mode="state"`` only, runs no camera,
      pipeline or filter: the state rung's observations, rewards and ends are the same (to
      the bit, for a fixed task), a step several times faster (``pour-gym bench --part env
      --liquid-model flow``), ``info``'s camera heights NaN or None,
      and the env's ``np_random`` no longer draws the device's noise (so drawn tasks follow
      another sequence).

    ``reset(seed=..., options={...})`` accepts the task keys (liquid, bottle, cup,
    initial_volume_ml, target_height_mm, initial_cup_height_mm) for one episode, and
    ``wrist_angle_rad`` (0-1.2 rad, below every bottle's stream onset) for a start tilted that
    far, at rest (the wrist driven there during reset, the liquid moving along): a device of
    training curricula, never used by ``pour-gym evaluate``.

    ## Version History
    * v0 (pour_gym 0.1.0, unchanged in 0.2.0): the first version: the particle and flow
      liquids (``liquid_model``), the loop delays on by default (``sensing_latency_s`` 0.2 s,
      ``actuation_latency_s`` 0.1 s), and a cup the camera cannot find runs the episode
      without measurements, with a warning.
    * v0 (pour_gym 0.3.0): the camera sees the simulated liquid (the particles' reconstructed
      surface, the flow liquid's level with its crater, the stream down into the cup, splashes
      and spill), never read from the scored height; the filter and the loop delay refitted to it
      (``sensing_latency_s`` 0.6 s).
    * v0 (pour_gym 0.4.0): ``randomize`` (randomised physics and perception per episode) and
      ``info["physics"]``; without it, the episodes of 0.3.0 step for step. Unset volumes and
      targets are drawn continuously, off the grid's pairs (0.3.0 drew the grid's values).
    * v1 (pour_gym 0.5.0): the camera sees a structured-light device's view of the pour: the
      stream as thick as its flow and returned only where it fills the device's correlation
      window, a disturbed surface matched over that window (no longer on/off); liquid is
      present when the height exceeds five of its standard errors (was 1.5 mm of raw height);
      the filter's rate starts from its first two readings; the filter and the loop delay
      refitted (``sensing_latency_s`` 0.3 s). New, off by default: ``obs_mode``,
      ``obs_action_history``, ``obs_time_left`` and the ``wrist_angle_rad`` reset option.
      ``Pour-v0`` is no longer registered (``gym.make`` says to use ``Pour-v1``).
    * v1 (pour_gym 0.6.0): unchanged, episode for episode (the release renames a shipped agent).
    * v1 (unreleased): unchanged, episode for episode; new, on by default: ``camera`` (False
      skips the camera on the state rung).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        liquid: str | None = None,
        bottle: str | None = None,
        cup: str | None = None,
        initial_volume_ml: float | None = None,
        target_height_mm: float | None = None,
        initial_cup_height_mm: float | None = 0.0,
        control_hz: float = 10.0,
        render_mode: str | None = None,
        max_wrist_speed: float = 1.0,
        success_tolerance_mm: float = 5.0,
        max_spill_ml: float = 5.0,
        max_spill_end_ml: float = 50.0,
        sensor_dropout: float = 0.0,
        observe_depth: bool = False,
        particle_spacing: float = 0.005,
        liquid_model: str = "particles",
        sensing_latency_s: float = SENSING_LATENCY_S,
        actuation_latency_s: float = ACTUATION_LATENCY_S,
        render_view: str = "side",
        randomize: bool | dict = False,
        obs_action_history: int = 0,
        obs_time_left: bool = False,
        obs_mode: str = "camera",
        time_limit_steps: int = DEFAULT_MAX_EPISODE_STEPS,
        camera: bool = True,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if render_view not in RENDER_VIEWS:
            raise ValueError(
                f"render_view must be one of {', '.join(RENDER_VIEWS)}, got {render_view!r}"
            )
        _check_observation(
            obs_mode, obs_action_history, time_limit_steps, camera, observe_depth, render_view
        )
        if not 1.0 <= control_hz <= 60.0:
            raise ValueError(f"control_hz must be in [1, 60] Hz, got {control_hz}")
        if not 0.0 <= sensor_dropout < 1.0:
            raise ValueError(f"sensor_dropout must be in [0, 1), got {sensor_dropout}")
        if not 0.05 <= max_wrist_speed <= 3.0:
            raise ValueError(f"max_wrist_speed must be in [0.05, 3] rad/s, got {max_wrist_speed}")
        for name, val in (
            ("sensing_latency_s", sensing_latency_s),
            ("actuation_latency_s", actuation_latency_s),
        ):
            if not 0.0 <= val <= 2.0:
                raise ValueError(f"{name} must be in [0, 2] s, got {val}")
        self.render_mode = render_mode
        self.render_view = render_view
        self._side: SideView | None = None
        self._fixed = {
            "liquid": liquid,
            "bottle": bottle,
            "cup": cup,
            "initial_volume_ml": initial_volume_ml,
            "target_height_mm": target_height_mm,
            "initial_cup_height_mm": initial_cup_height_mm,
        }
        # Fail at construction on impossible fixed values, with the message validate() gives.
        if all(v is not None for v in self._fixed.values()):
            Task(**self._fixed).validate()
        else:
            sample_task(np.random.default_rng(0), self._fixed)
        self.control_hz = float(control_hz)
        self.max_wrist_speed = float(max_wrist_speed)
        self.scoring = Scoring(
            float(success_tolerance_mm), float(max_spill_ml), float(max_spill_end_ml)
        )
        self.sensor_dropout = float(sensor_dropout)
        self.sensing_latency_s = float(sensing_latency_s)
        self.actuation_latency_s = float(actuation_latency_s)
        self.observe_depth = bool(observe_depth)
        #: Whether the camera, the pipeline and the filter run (False: the state rung alone).
        self.camera = bool(camera)
        self._world_config = WorldConfig(
            control_hz=self.control_hz,
            pbf=PBFConfig(spacing=particle_spacing),
            wrist=WristConfig(max_speed=max(1.0, self.max_wrist_speed)),
            liquid_model=liquid_model,
        )
        self.liquid_model = liquid_model
        #: The ranges drawn per reset (None: no randomisation), see :mod:`pour_gym.randomize`.
        self.randomize = rnd.parse(randomize, liquid_model)
        self._flow_nominal = FlowConfig.fitted() if liquid_model == "flow" else None
        self.physics: dict[str, float] = {}
        dt = self._world_config.control_dt
        self._sense_lag = int(round(self.sensing_latency_s / dt))
        self._act_lag = int(round(self.actuation_latency_s / dt))
        self.obs_mode = obs_mode
        self.obs_action_history = int(obs_action_history)
        self.obs_time_left = bool(obs_time_left)
        self.time_limit_steps = int(time_limit_steps)
        spec = obs_spec(obs_mode, self.obs_action_history, self.obs_time_left)
        self._obs_low = np.array([e[2] for e in spec], np.float32)
        self._obs_high = np.array([e[3] for e in spec], np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        state = spaces.Box(self._obs_low, self._obs_high, dtype=np.float32)
        if self.observe_depth:
            depth = spaces.Box(0.0, 5.0, (DEPTH_SIZE, DEPTH_SIZE), np.float32)
            self.observation_space = spaces.Dict({"state": state, "depth": depth})
        else:
            self.observation_space = state
        self.world: PourWorld | None = None
        self.sensing: HeightSensing | None = None
        self.task: Task | None = None
        self._world_key: tuple | None = None
        self._worlds: dict[tuple, tuple[PourWorld, HeightSensing]] = {}

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        valid = (*TASK_KEYS, START_ANGLE_KEY)
        unknown = set(options) - set(valid)
        if unknown:
            raise ValueError(f"unknown options key(s) {sorted(unknown)}; valid: {', '.join(valid)}")
        start_angle = options.pop(START_ANGLE_KEY, None)
        start_angle = 0.0 if start_angle is None else float(start_angle)
        if not 0.0 <= start_angle <= START_ANGLE_MAX:
            raise ValueError(
                f"{START_ANGLE_KEY} must be in [0, {START_ANGLE_MAX}] rad (below the stream's "
                f"onset), got {start_angle}"
            )
        fixed = {**self._fixed, **{k: v for k, v in options.items() if v is not None}}
        self.task = sample_task(self.np_random, fixed)
        self._steps = 0
        with self._context("reset"):
            reading = self._reset_parts(start_angle)
        self._reading = reading
        t = self.task
        self._score = PourScore(t.target_height_mm, self.world.cup.capacity_ml, self.scoring)
        vol = self.world.volumes()
        terms = self._score.reset(self.world.true_height_mm(), vol.cup_ml, vol.spilled_ml)
        return self._obs(reading), self._info(reading, terms, False)

    def _reset_parts(self, start_angle: float = 0.0) -> HeightReading:
        t = self.task
        key = (t.liquid, t.bottle, t.cup)
        volume_ml = t.initial_volume_ml
        if self.randomize is not None:
            self.physics = rnd.draw(self.randomize, self.np_random)
            volume_ml *= self.physics.get("bottle_volume_scale", 1.0)
            self._build_randomized()
        elif key != self._world_key:
            # A world per liquid, bottle and cup (30 at most), built once: reset() puts every
            # part of it back (wrist, liquid, filter, latency queues), so a world carries
            # nothing from one episode to the next (tests/test_env.py runs a seed after others).
            if key not in self._worlds:
                world = PourWorld(t.liquid, t.bottle, t.cup, self._world_config)
                sensing = None
                if self.camera:
                    sensing = HeightSensing(
                        world, dropout=self.sensor_dropout, latency_steps=self._sense_lag
                    )
                    sensing.whole_crop = self.observe_depth  # the observation shows the crop
                self._worlds[key] = (world, sensing)
            self.world, self.sensing = self._worlds[key]
            self._world_key = key
        self.world.reset(volume_ml, t.initial_cup_height_mm)
        if start_angle > 0.0:
            self.world.tilt_to(start_angle)
        self._actions = deque([0.0] * self._act_lag)
        self._history = deque([0.0] * self.obs_action_history, maxlen=self.obs_action_history)
        self._last_true_mm = self.world.true_height_mm()
        self._true_rate = 0.0
        if self.sensing is None:
            return NO_READING
        reading = self.sensing.reset(self.np_random)
        if not self.sensing.cup_found:
            warnings.warn(
                f"Pour-v1: the cup was not found in {self.sensing.detect_tries} frames; the "
                f"episode runs without measurements ({self._where()})",
                RuntimeWarning,
                stacklevel=3,
            )
        return reading

    def _build_randomized(self) -> None:
        """This episode's world and sensing from the drawn :attr:`physics` (the world of the
        last randomised episode closed: every draw builds its own)."""
        t, ph, cfg = self.task, self.physics, self._world_config
        dt = cfg.control_dt
        self._close_randomized()
        if self._flow_nominal is not None:
            f = self._flow_nominal
            cd = f.discharge * ph.get("discharge_scale", 1.0)
            cfg = replace(cfg, flow=replace(f, discharge=cd))
        pbf = cfg.pbf
        cfg = replace(
            cfg,
            pbf=replace(pbf, wall_shear_scale=pbf.wall_shear_scale * ph.get("wall_shear_scale", 1)),
            wrist=replace(cfg.wrist, max_accel=ph.get("max_accel", cfg.wrist.max_accel)),
        )
        world = PourWorld(
            rnd.vary_liquid(get_liquid(t.liquid), ph.get("viscosity_scale", 1.0)),
            t.bottle,
            rnd.vary_cup(
                get_cup(t.cup), ph.get("cup_depth_scale", 1.0), ph.get("cup_flare_scale", 1.0)
            ),
            cfg,
        )
        self._act_lag = int(round(ph.get("actuation_latency_s", self.actuation_latency_s) / dt))
        self._world_key = None  # the catalog's worlds are not this one
        if not self.camera:
            self.world, self.sensing = world, None
            return
        camera = rnd.vary_camera(
            CameraConfig(),
            ph.get("camera_pitch_deg", 0.0),
            ph.get("camera_yaw_deg", 0.0),
            tuple(ph.get(f"camera_{a}_mm", 0.0) for a in "xyz"),
        )
        latency = ph.get("sensing_latency_s", self.sensing_latency_s)
        sensing = HeightSensing(
            world,
            camera=camera,
            dropout=ph.get("frame_dropout", self.sensor_dropout),
            latency_steps=int(round(latency / dt)),
            latency_jitter=ph.get("latency_jitter", 0.0),
        )
        sensing.sensor.error = DeviceError(
            1e-3 * ph.get("depth_bias_mm", 0.0),
            ph.get("depth_scale", 1.0),
            ph.get("noise_scale", 1.0),
        )
        sensing.whole_crop = self.observe_depth
        sensing.sensor.cast_full_frames = True
        self.world, self.sensing = world, sensing

    def _close_randomized(self) -> None:
        if self.world is not None and all(self.world is not w for w, _ in self._worlds.values()):
            self.world.close()
        self.world = None

    def _where(self) -> str:
        return f"task {self.task}, reset seed {self.np_random_seed}, step {self._steps}"

    @contextmanager
    def _context(self, what: str):
        """Re-raise an internal error with the task and the seed that reproduce it."""
        try:
            yield
        except Exception as err:
            raise RuntimeError(f"Pour-v1 {what} failed: {err!r} ({self._where()})") from err

    def step(self, action):
        if self.world is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float64)
        if a.shape not in ((1,), ()):
            raise ValueError(f"action must have shape (1,), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {action}")
        a = float(np.clip(a.reshape(-1)[0], -1.0, 1.0))
        self._steps += 1
        with self._context("step"):
            world = self.world
            # The wrist acts on the action given actuation_latency_s ago.
            self._actions.append(a)
            world.step(self._actions.popleft() * self.max_wrist_speed)
            if self.obs_action_history:
                self._history.append(a)
            true_mm = world.true_height_mm()
            self._true_rate = (true_mm - self._last_true_mm) / world.control_dt
            self._last_true_mm = true_mm
            reading = NO_READING if self.sensing is None else self.sensing.step(self.np_random)
            self._reading = reading
            out = self._score.step(
                world.true_height_mm(), world.volumes(), world.wrist_angle, world.control_dt
            )
            info = self._info(reading, out.terms, out.success)
            obs = self._obs(reading)
        return obs, out.reward, out.terminated, False, info

    def render(self):
        if self.render_mode != "rgb_array" or self.world is None:
            return None
        if self.render_view == "side":
            if self._side is None or self._side.world is not self.world:
                self._side = SideView(self.world)
            return self._side.render()
        frame = self.sensing.sensor.capture(
            self.world.liquid.view(), np.random.default_rng(0), full=True
        )
        return frame.rgb

    def close(self) -> None:
        self._close_randomized()
        for world, _ in self._worlds.values():
            world.close()
        self._worlds.clear()
        self.world = None
        self.sensing = None
        self._side = None
        self._world_key = None

    # ------------------------------------------------------------------ helpers
    def _obs(self, r: HeightReading):
        t = self.task
        if self.obs_mode == "state":
            # The simulator's truth, as ManiSkill's and Isaac Lab's state observations.
            height, rate, valid, age = self._last_true_mm, self._true_rate, 1.0, 0.0
        else:
            height, rate, valid, age = r.estimated_mm, r.rate_mm_s, float(r.valid), r.age_s
        entries = [
            height,
            rate,
            t.target_height_mm,
            t.target_height_mm - height,
            self.world.wrist_angle,
            self.world.wrist_velocity,
            valid,
            age,
            float(self.world.liquid_props.transparent),
        ]
        if self.obs_mode == "state":
            entries.append(self.world.volumes().flight_ml)
        entries += list(self._history)
        if self.obs_time_left:
            entries.append((self.time_limit_steps - self._steps) / self.control_hz)
        state = np.clip(np.array(entries), self._obs_low, self._obs_high).astype(np.float32)
        if not self.observe_depth:
            return state
        d = self.sensing.last_frame.depth
        iy = (np.arange(DEPTH_SIZE) * d.shape[0] / DEPTH_SIZE).astype(int)
        ix = (np.arange(DEPTH_SIZE) * d.shape[1] / DEPTH_SIZE).astype(int)
        depth = np.clip(d[np.ix_(iy, ix)], 0.0, 5.0).astype(np.float32)
        return {"state": state, "depth": depth}

    def _info(self, r: HeightReading, terms: dict, success: bool) -> dict:
        v = self.world.volumes()
        t = self.task
        return {
            "true_height_mm": float(self.world.true_height_mm()),
            "estimated_height_mm": float(r.estimated_mm),
            "raw_height_mm": None if r.raw_mm is None else float(r.raw_mm),
            "measured_height_mm": None if r.measured_mm is None else float(r.measured_mm),
            "target_height_mm": float(t.target_height_mm),
            "bottle_ml": v.bottle_ml,
            "cup_ml": v.cup_ml,
            "in_flight_ml": v.flight_ml,
            "spilled_ml": v.spilled_ml,
            "wrist_angle_rad": float(self.world.wrist_angle),
            "liquid": self.world.liquid_props.name,
            "bottle": self.world.bottle.name,
            "cup": self.world.cup.name,
            "initial_volume_ml": float(t.initial_volume_ml),
            "initial_cup_height_mm": float(t.initial_cup_height_mm),
            **{k: float(terms[k]) for k in REWARD_TERMS},
            "physics": dict(self.physics),
            "is_success": success,
        }
