"""PPO training on NermoTerrain-v0 (SB3), in the CleanRL / RL Zoo spirit: one short function,
hyper-parameters in YAML per terrain family (config/ppo/<family>.yaml),
every run reproducible from the config.yaml it writes.

Resolution order of a run's config: the terrain family's YAML < --config FILE < explicit
CLI flags. The resolved config (all hyper-parameters, terrain, seed, envs, steps, git
commit, the exact command line) goes to OUT/config.yaml before training starts, so
`./nermo train --config OUT/config.yaml --out OUT2` repeats the run.

Run directory (policy_io knows the file names):
    config.yaml            the resolved config
    model.zip              SB3 PPO (pickle inside: trusted paths only, see policy_io)
    vecnormalize.pkl       VecNormalize statistics (SB3 format, for resuming / SB3 tools)
    policy.npz             weights-only export (actor MLP + obs mean/var/clip): no pickle
    monitor/env<i>.monitor.csv   one row per episode: r, l, t, success, progress, fell, off_line
    logs/progress.csv, logs/events.out.tfevents.*   SB3 logger (csv + TensorBoard)
    checkpoints/model_<N>_steps.zip + model_vecnormalize_<N>_steps.pkl
"""
from __future__ import annotations

import copy
import datetime as _dt
import re
import subprocess
from pathlib import Path

import numpy as np
import yaml

from nermo_policy.paths import config_dir
from nermo_sim.terrain import TERRAINS

FAMILIES = tuple(TERRAINS)          # one PPO config and one task file per terrain family
EPISODE_KEYS = ("success", "progress", "fell", "off_line", "episode_time")

# key -> type (or a nested schema); None in a tuple = may be null
SCHEMA = {
    "terrain": str,
    "terrain_mix": (list, None),  # training episodes draw their terrain from these specs (one family); null = terrain
    "seed": int,
    "n_envs": int,
    "total_timesteps": int,
    "checkpoint_every": int,
    "max_strides": (int, None),
    "gait": (str, None),       # footfall pattern (decoder.GAITS); null = the task file's, written resolved
    "action_bounds": (dict, None),  # the run's own action range {rho|theta|frequency: {low, high}} inside
                                    # config/action_bounds.yaml's limits; null = the table's range; written resolved
    "init_from": (str, None),  # a run dir: start from its weights and normalisation (curriculum), null = fresh
    "task": (dict, None),      # reward + episode constants (task-file format) merged over config/tasks/<family>.yaml,
                               # null = that file; written resolved (in full), so a run carries its reward
    "normalize": {"obs": bool, "reward": bool, "clip_obs": float, "clip_reward": float},
    "ppo": {"learning_rate": float, "n_steps": int, "batch_size": int, "n_epochs": int, "gamma": float,
            "gae_lambda": float, "clip_range": float, "ent_coef": float, "vf_coef": float,
            "max_grad_norm": float, "target_kl": (float, None)},
    "policy": {"net_arch": list, "activation": str, "log_std_init": float, "ortho_init": bool,
               "reset_log_std": (float, None)},   # with init_from: the action noise's log std restarts here;
                                                  # null = the parent's
    "meta": dict,            # written by train (git commit, command line, ...); ignored on input
}
POSITIVE = {"n_envs", "total_timesteps", "checkpoint_every", "ppo.n_steps", "ppo.batch_size", "ppo.n_epochs",
            "ppo.learning_rate", "normalize.clip_obs", "normalize.clip_reward", "max_strides", "ppo.clip_range",
            "ppo.max_grad_norm", "ppo.target_kl"}
NON_NEGATIVE = {"ppo.ent_coef", "ppo.vf_coef",      # a negative coefficient would reward entropy loss / value error
                "seed"}                             # numpy seeds are non-negative
MAX_ENVS = 64          # env worker processes (n_envs, eval --workers); 8 already share 2 cores well (docs/training.md)
UNIT = {"ppo.gamma", "ppo.gae_lambda"}
ACTIVATIONS = ("tanh", "relu")


class ConfigError(ValueError):
    """A training config with an unknown, mistyped or out-of-range key (one line)."""


def _type_ok(value, kind) -> bool:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    for k in kinds:
        if k is None and value is None:
            return True
        if k is float and isinstance(value, (int, float)) and not isinstance(value, bool):
            return True
        if k is int and isinstance(value, int) and not isinstance(value, bool):
            return True
        if k in (str, bool, list, dict) and isinstance(value, k):
            return True
    return False


def _kind_name(kind) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " or ".join("null" if k is None else k.__name__ for k in kinds)


def validate(cfg: dict, source: str = "config", schema: dict = SCHEMA, prefix: str = "") -> None:
    if not isinstance(cfg, dict):
        raise ConfigError(f"{source}: {prefix.rstrip('.') or 'top level'} must be a mapping, got {type(cfg).__name__}")
    for key, value in cfg.items():
        name = prefix + str(key)
        if key not in schema:
            raise ConfigError(f"{source}: unknown key '{name}'; allowed{' in ' + prefix.rstrip('.') if prefix else ''}: "
                              + ", ".join(schema))
        kind = schema[key]
        if isinstance(kind, dict):
            validate(value, source, kind, name + ".")
            continue
        if not _type_ok(value, kind):
            hint = ""
            if isinstance(value, str) and re.fullmatch(r"[+-]?\d+(\.\d*)?[eE][+-]?\d+", value.strip()):
                hint = f" (YAML reads {value} as text: write it with a point, e.g. {float(value):.1e})"
            raise ConfigError(f"{source}: '{name}' must be {_kind_name(kind)}, got {value!r}{hint}")
        if isinstance(value, float) and not np.isfinite(value):     # NaN passes no comparison below
            raise ConfigError(f"{source}: '{name}' must be a finite number, got {value!r}")
        if name in POSITIVE and value is not None and not value > 0:
            raise ConfigError(f"{source}: '{name}' must be > 0, got {value!r}")
        if name in NON_NEGATIVE and not value >= 0:
            raise ConfigError(f"{source}: '{name}' must be >= 0, got {value!r}")
        if name == "n_envs" and value > MAX_ENVS:
            raise ConfigError(f"{source}: 'n_envs' must be <= {MAX_ENVS} (one process each), got {value!r}")
        if name in UNIT and not 0 < value <= 1:
            raise ConfigError(f"{source}: '{name}' must be in (0, 1], got {value!r}")
        if name == "terrain_mix" and value is not None and not (value and all(isinstance(v, str) for v in value)):
            raise ConfigError(f"{source}: 'terrain_mix' must be a non-empty list of terrain specs or null, got {value!r}")
        if name == "gait" and value is not None:
            from nermo_policy.decoder import GAITS
            if value not in GAITS:
                raise ConfigError(f"{source}: 'gait' must be one of {', '.join(sorted(GAITS))} or null, got {value!r}")
        if name == "policy.activation" and value not in ACTIVATIONS:
            raise ConfigError(f"{source}: 'policy.activation' must be one of {', '.join(ACTIVATIONS)}, got {value!r}")
        if name == "policy.net_arch" and not (value and all(isinstance(v, int) and not isinstance(v, bool) and v > 0
                                                            for v in value)):
            raise ConfigError(f"{source}: 'policy.net_arch' must be a non-empty list of positive ints "
                              f"(hidden layer sizes), got {value!r}")


def read_yaml(path) -> dict:
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"config {path} is a directory; give its config.yaml (or another YAML file)")
    if not path.is_file():
        hint = (": a terrain family needs its config/ppo/<family>.yaml and config/tasks/<family>.yaml "
                "(docs/extending.md)") if path.parent == config_dir() / "ppo" else ""
        raise ConfigError(f"no config file {path}{hint}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    data = data or {}
    validate(data, str(path))
    return data


def family_file(family: str) -> Path:
    return config_dir() / "ppo" / f"{family}.yaml"


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict) and k != "meta":
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def terrain_family(spec: str) -> str:
    from nermo_sim.terrain import parse_terrain
    return parse_terrain(spec).name                 # TerrainSpecError on a bad spec


def resolve(terrain: str | None = None, config: str | None = None, **overrides) -> dict:
    """Family defaults < config file < overrides (None = not given). Validated; every key present."""
    user = read_yaml(config) if config else {}
    spec = terrain if terrain is not None else user.get("terrain")
    if spec is None:
        raise ConfigError("no terrain: give --terrain SPEC (or a --config with a 'terrain' key)")
    from nermo_sim.terrain import TerrainSpecError
    try:
        family = terrain_family(spec)
    except TerrainSpecError as exc:
        if terrain is None:     # the spec is the config file's: say so in its error
            raise ConfigError(f"{config}: 'terrain': {exc}") from None
        raise
    cfg = read_yaml(family_file(family))
    cfg = _merge(cfg, {k: v for k, v in user.items() if k != "meta"})
    cfg["terrain"] = spec
    for k, v in overrides.items():
        if v is not None:
            cfg[k] = v
    validate(cfg, "resolved config")
    missing = [k for k in SCHEMA if k not in cfg and k != "meta"]
    missing += [f"{k}.{s}" for k, sub in SCHEMA.items() if isinstance(sub, dict) and isinstance(cfg.get(k), dict)
                for s in sub if s not in cfg[k]]
    if missing:
        raise ConfigError(f"config lacks key(s) {', '.join(missing)} (see {family_file(family)})")
    if cfg["terrain_mix"] is not None:
        for mixed in cfg["terrain_mix"]:
            if ":" not in mixed and "=" in mixed:
                raise ConfigError(f"terrain_mix: {mixed!r} is a spec's parameter on its own: YAML splits a "
                                  "[a, b] flow list at every comma; write one spec per '- ' line")
            try:
                mixed_family = terrain_family(mixed)
            except TerrainSpecError as exc:
                raise ConfigError(f"terrain_mix: {exc}") from None
            if mixed_family != family:
                raise ConfigError(f"terrain_mix: {mixed!r} is of family '{mixed_family}', the run's terrain "
                                  f"{spec!r} of '{family}'; a mix shares one task file, so one family")
    rollout = cfg["ppo"]["n_steps"] * cfg["n_envs"]
    if rollout % cfg["ppo"]["batch_size"]:      # SB3 would train on a truncated last mini-batch (and warn)
        raise ConfigError(f"ppo.batch_size ({cfg['ppo']['batch_size']}) must divide ppo.n_steps x n_envs "
                          f"({cfg['ppo']['n_steps']} x {cfg['n_envs']} = {rollout} strides per update)")
    if cfg["policy"]["reset_log_std"] is not None and not cfg["init_from"]:
        raise ConfigError("'policy.reset_log_std' restarts a parent's noise and needs 'init_from' (--init-from); "
                          "a fresh run starts at 'policy.log_std_init'")
    from nermo_policy.reward import RewardTask, TaskFileError
    try:
        base = RewardTask.for_terrain(family)
        # the task file, overridden key by key by the config's 'task' (a partial mapping is fine)
        where = f"{config}: section 'task'" if config else "config section 'task'"
        named = (cfg["task"] or {}).get("name")
        if named is not None and named != family:
            raise ConfigError(f"{where}: its task is family {named!r}, but the terrain {cfg['terrain']!r} is "
                              f"{family!r}: a task is merged over config/tasks/{family}.yaml, and another "
                              f"family's constants would train {family} with its reward; drop 'task' (or give "
                              "only the keys to change) to use this family's task")
        task = RewardTask.from_mapping(_merge(base.as_dict(), cfg["task"] or {}), where)
        cfg["task"] = RewardTask.resolve(task, family).as_dict()       # checked against the terrain
    except TaskFileError as exc:
        raise ConfigError(str(exc)) from None
    if cfg["gait"] is None:          # record the gait actually used, so the run carries it
        cfg["gait"] = cfg["task"]["gait"]
    cfg["action_bounds"] = action_range(cfg["action_bounds"], f"{config or 'config'}: 'action_bounds'")
    cfg["meta"] = {"family": family, "family_file": str(family_file(family)), "config_file": config,
                   "task_file": base.source}
    return cfg


def action_range(ranges: dict | None, source: str = "action_bounds") -> dict:
    """A run's action range, resolved: {rho, theta, frequency: {low, high}}, the table's
    (config/action_bounds.yaml) where `ranges` names no other; ConfigError if it leaves the limits."""
    from nermo_policy.decoder import ActionBounds, ActionBoundsError
    try:
        return ActionBounds.of(ranges, source).ranges()
    except ActionBoundsError as exc:
        raise ConfigError(str(exc)) from None


def task_of(cfg: dict):
    """The RewardTask a resolved config trains with (its 'task' section)."""
    from nermo_policy.reward import RewardTask
    return RewardTask.from_mapping(cfg["task"], "config section 'task'")


def git_commit() -> str:
    root = Path(__file__).resolve().parent
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root, capture_output=True,
                               text=True, timeout=5).stdout.strip()
        return (sha or "unknown") + ("-dirty" if dirty else "")
    except Exception:
        return "unknown"


# ---------------------------------------------------------------------------- envs
def make_env(terrain, seed: int, max_strides, monitor_file: str | None, gait: str | None = None, task=None,
             action_bounds: dict | None = None):
    """A picklable thunk for SubprocVecEnv: one env, one torch thread, Monitor CSV.
    terrain: a spec, or a list of specs (a terrain mix: the monitor then also records each
    episode's terrain). task: a RewardTask (None = the terrain family's task file)."""
    keys = EPISODE_KEYS if isinstance(terrain, str) else EPISODE_KEYS + ("terrain",)

    def thunk():
        import gymnasium as gym
        import torch
        from stable_baselines3.common.monitor import Monitor
        import nermo_policy  # noqa: F401  (registers the env)
        torch.set_num_threads(1)
        env = gym.make("NermoTerrain-v0", terrain=terrain, seed=seed, max_strides=max_strides, gait=gait, task=task,
                       action_bounds=action_bounds)
        env = _EpisodeKeys(env)
        env = Monitor(env, filename=monitor_file, info_keywords=keys)
        env.reset(seed=seed)
        env.action_space.seed(seed)
        return env
    return thunk


def _episode_keys_wrapper():
    import gymnasium as gym

    class EpisodeKeys(gym.Wrapper):
        """Make the episode monitor's keys present on every last step (a diverged step lacks some)."""
        def step(self, action):
            obs, r, term, trunc, info = self.env.step(action)
            if term or trunc:
                for k in EPISODE_KEYS:
                    info.setdefault(k, float("nan") if k in ("progress", "episode_time") else False)
            return obs, r, term, trunc, info
    return EpisodeKeys


def _EpisodeKeys(env):
    return _episode_keys_wrapper()(env)


def build_vec_env(cfg: dict, out: Path | None, wrap=None):
    """The run's VecNormalize(SubprocVecEnv) of cfg['n_envs'] workers (DummyVecEnv for one).
    wrap: an optional function applied to each worker's env thunk (a benchmark's timing wrapper)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize
    n = cfg["n_envs"]
    mon = None if out is None else out / "monitor"
    if mon is not None:
        mon.mkdir(parents=True, exist_ok=True)
    task = task_of(cfg)
    fns = [make_env(cfg["terrain_mix"] or cfg["terrain"], cfg["seed"] + i, cfg["max_strides"],
                    None if mon is None else str(mon / f"env{i}"),
                    cfg.get("gait"), task, cfg.get("action_bounds")) for i in range(n)]
    if wrap is not None:
        fns = [wrap(fn) for fn in fns]
    venv = SubprocVecEnv(fns) if n > 1 else DummyVecEnv(fns)
    venv.seed(cfg["seed"])
    norm = cfg["normalize"]
    return VecNormalize(venv, norm_obs=norm["obs"], norm_reward=norm["reward"], clip_obs=norm["clip_obs"],
                        clip_reward=norm["clip_reward"], gamma=cfg["ppo"]["gamma"])


def build_model(cfg: dict, venv, tensorboard: bool = True):
    import torch
    from stable_baselines3 import PPO
    pol = cfg["policy"]
    policy_kwargs = {"net_arch": dict(pi=list(pol["net_arch"]), vf=list(pol["net_arch"])),
                     "activation_fn": {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[pol["activation"]],
                     "log_std_init": pol["log_std_init"], "ortho_init": pol["ortho_init"]}
    return PPO("MlpPolicy", venv, seed=cfg["seed"], device="cpu", verbose=0, policy_kwargs=policy_kwargs, **cfg["ppo"])


def init_state(source, cfg: dict | None = None):
    """The TrainState a curriculum stage starts from: a run directory (model.zip +
    vecnormalize.pkl), a shipped policy directory or file (train_state.npz). ConfigError
    (one line) if it, or the config.yaml beside it (its action range), cannot be read, or if
    its network is not the one `cfg` (the new run's config) builds; called before the new
    run's directory is made."""
    from nermo_policy import policy_io
    from nermo_policy.decoder import ActionBoundsError
    try:
        state = policy_io.train_state_from_run(source)
        policy_io.trained_action_bounds(state.source)
        parent_cfg = policy_io.training_config(state.source) or {}
    except (policy_io.PolicyFileError, ActionBoundsError) as exc:
        raise ConfigError(f"init_from: {exc}") from None
    if cfg is not None:
        check_parent_network(state, parent_cfg, cfg)
    return state


def check_parent_network(state, parent_cfg: dict, cfg: dict) -> None:
    """ConfigError naming both sides unless the parent's weights fit the network `cfg` builds:
    the same hidden layers (from the weights' shapes) and, where the parent's config.yaml says
    it, the same activation (weights of a tanh network copied into a relu one run silently)."""
    hidden, i = [], 0
    while f"mlp_extractor.policy_net.{i}.weight" in state.params:
        hidden.append(int(state.params[f"mlp_extractor.policy_net.{i}.weight"].shape[0]))
        i += 2
    want = list(cfg["policy"]["net_arch"])
    theirs = (parent_cfg.get("policy") or {}).get("activation")
    mine = cfg["policy"]["activation"]
    if hidden != want or (theirs is not None and theirs != mine):
        raise ConfigError(f"init_from {state.source}: the parent's hidden layers are {hidden} "
                          f"{theirs or '(activation not recorded)'}, this config's {want} {mine}; "
                          "a curriculum stage keeps its parent's network (policy.net_arch, policy.activation)")


def remap_action_range(state, parent, child):
    """`state` (a TrainState) with its action outputs re-expressed in another action range.

    parent, child: the ActionBounds of the parent's run and of the new one. The normalised
    action a of the parent means the physical low + (a + 1) (high - low) / 2; the same physical
    action in the child's range is a' = s a + c. Scaling the action head's rows and shifting its
    biases (and the previous action's observation statistics, the same affine map, so the network
    sees the same normalised input) starts the stage with the parent's physical actions wherever
    the parent's mean lay inside [-1, 1]; where it pressed beyond a bound, the child's wider
    range now gives what it pressed for. The noise std scales by s. Same ranges: `state` itself."""
    import dataclasses
    from nermo_policy.protocol import FEATURE_SIZE
    if parent.same_range(child):
        return state
    span = child.high - child.low
    s = (parent.high - parent.low) / span
    c = s - 1.0 + 2.0 * (parent.low - child.low) / span
    params = dict(state.params)
    params["action_net.weight"] = state.params["action_net.weight"] * s[:, None].astype(np.float32)
    params["action_net.bias"] = (state.params["action_net.bias"] * s + c).astype(np.float32)
    params["log_std"] = (state.params["log_std"] + np.log(s)).astype(np.float32)
    mean, var = state.obs_mean.copy(), state.obs_var.copy()
    tail = slice(FEATURE_SIZE, FEATURE_SIZE + s.size)
    mean[tail] = s * mean[tail] + c
    var[tail] = s * s * var[tail]
    return dataclasses.replace(state, params=params, obs_mean=mean, obs_var=var)


def init_from_run(model, venv, source, reset_log_std: float | None = None, action_bounds=None) -> None:
    """Curriculum start: copy another run's policy/value weights and observation statistics.

    source: a TrainState or what init_state() reads. The optimiser, the learning-rate
    schedule and the reward statistics start fresh; the source must have the same
    observation/action spaces and network (checked by torch). No random generator is
    touched: a stage run with seed S draws the random numbers of a fresh run with seed S.
    (Until 2026-12-15 the parent's model.zip was loaded here with SB3's PPO.load, which
    reseeded the global generators with the parent's seed: the shipped stairs10 was trained
    that way: docs/training.md, "Seeds of a stage".)
    reset_log_std: set every action's noise log std to this after the copy (a stage on a new
    task explores again; a long chain narrows the parent's noise to std ~0.1); None = keep it.
    action_bounds: this run's ActionBounds; if the parent (its config.yaml) had another action
    range, its outputs are re-expressed in this one first (remap_action_range). None = the table's.
    """
    import torch
    from stable_baselines3.common.running_mean_std import RunningMeanStd
    from nermo_policy import policy_io
    state = source if isinstance(source, policy_io.TrainState) else init_state(source)
    try:
        parent = policy_io.trained_action_bounds(state.source)
    except ValueError as exc:
        raise ConfigError(f"init_from {state.source}: {exc}") from None
    state = remap_action_range(state, parent, action_bounds or policy_io.ActionBounds.load())
    try:
        model.policy.load_state_dict({k: torch.as_tensor(v) for k, v in state.params.items()})
    except RuntimeError as exc:
        raise ConfigError(f"init_from {state.source}: its network does not match this config's "
                          f"({exc.__class__.__name__})") from None
    if reset_log_std is not None:
        with torch.no_grad():
            model.policy.log_std.fill_(float(reset_log_std))
    rms = RunningMeanStd(shape=state.obs_mean.shape)
    rms.mean, rms.var, rms.count = state.obs_mean.copy(), state.obs_var.copy(), state.obs_count
    venv.obs_rms = rms


def save_run(model, venv, out: Path, obs_normalised: bool) -> None:
    """Write a run's model.zip, vecnormalize.pkl, the weights-only policy.npz and the
    train_state.npz a later stage can --init-from into `out`."""
    from nermo_policy import policy_io
    model.save(out / policy_io.MODEL_FILE)
    venv.save(str(out / policy_io.VECNORM_FILE))
    norm = None
    if obs_normalised:
        rms = venv.obs_rms
        norm = policy_io.ObsNorm(np.asarray(rms.mean, float), np.asarray(rms.var, float),
                                 float(venv.clip_obs), float(venv.epsilon))
    policy_io.export_npz(policy_io.Sb3Policy(model, norm, str(out)), out / policy_io.NPZ_FILE)
    policy_io.save_train_state(policy_io.train_state_of(model, venv.obs_rms, str(out)), out / policy_io.TRAIN_STATE_FILE)


def write_config(cfg: dict, out: Path, command: str | None) -> Path:
    cfg = copy.deepcopy(cfg)
    cfg["meta"].update({"git_commit": git_commit(), "command": command,
                        "created": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
                        "reproduce": f"./nermo train --config {out / 'config.yaml'} --out NEW_DIR"})
    import platform

    import gymnasium
    import mujoco
    import stable_baselines3
    import torch
    cfg["meta"]["versions"] = {"stable_baselines3": stable_baselines3.__version__, "torch": str(torch.__version__),
                               "gymnasium": gymnasium.__version__, "numpy": np.__version__,
                               "mujoco": mujoco.__version__, "python": platform.python_version()}
    p = out / "config.yaml"
    header = ("# nermo train: the resolved config of this run (family defaults < --config < CLI flags).\n"
              "# Reproduce: ./nermo train --config THIS_FILE --out NEW_DIR   ('meta' is recorded, not read)\n")
    p.write_text(header + yaml.safe_dump(cfg, sort_keys=False))
    return p


def start_model(cfg: dict, venv, start=None):
    """A run's PPO model before it learns: build_model, and for a curriculum stage (cfg's
    init_from) the parent's weights and statistics (init_from_run). start: the parent's state if
    the caller has read it already (init_state), else it is read here."""
    from nermo_policy import policy_io
    model = build_model(cfg, venv)
    if cfg.get("init_from"):
        init_from_run(model, venv, start if start is not None else init_state(cfg["init_from"]),
                      cfg["policy"]["reset_log_std"], policy_io.config_action_bounds(cfg))
    return model


def check_out(out) -> Path:
    """The run directory `out`, unless it already holds a run or is a file (ConfigError)."""
    from nermo_policy import policy_io
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out} is a file; --out names the run directory to create")
    if (out / policy_io.MODEL_FILE).exists() or (out / "config.yaml").exists():
        raise ConfigError(f"{out} already holds a run; choose another --out")
    return out


def strides_trained(cfg: dict) -> int:
    """The strides a run takes: SB3 collects whole updates (n_steps x n_envs strides) until
    total_timesteps is reached, so it is total_timesteps rounded up to a whole update."""
    per_update = cfg["ppo"]["n_steps"] * cfg["n_envs"]
    return -(-cfg["total_timesteps"] // per_update) * per_update


def train(cfg: dict, out, *, command: str | None = None, progress_bar: bool = True, start=None) -> Path:
    """Train PPO with a resolved config into the run directory `out`; returns it. start: the
    init_from TrainState if the caller has read it already (init_state), else it is read here."""
    import torch
    from stable_baselines3.common.callbacks import CheckpointCallback
    from stable_baselines3.common.logger import configure

    from nermo_policy import policy_io
    torch.set_num_threads(1)
    out = check_out(out)
    if start is None and cfg.get("init_from"):
        start = init_state(cfg["init_from"], cfg)   # a bad source costs no directory
    out.mkdir(parents=True, exist_ok=True)
    write_config(cfg, out, command)
    venv = build_vec_env(cfg, out)
    try:
        model = start_model(cfg, venv, start)
        model.set_logger(configure(str(out / "logs"), ["csv", "tensorboard"]))
        ckpt = CheckpointCallback(save_freq=max(cfg["checkpoint_every"] // cfg["n_envs"], 1),
                                  save_path=str(out / policy_io.CHECKPOINTS_DIR), name_prefix="model", save_vecnormalize=True)
        # the strides it will take, so that the progress bar ends at its total: the same training
        # as with total_timesteps (SB3 stops after the same update; every schedule is constant)
        model.learn(total_timesteps=strides_trained(cfg), callback=ckpt, progress_bar=progress_bar)
        save_run(model, venv, out, cfg["normalize"]["obs"])
    finally:
        venv.close()
    return out
