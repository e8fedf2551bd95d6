"""Loading, validating and exporting policies: the one place that knows the file layouts.

A policy maps the env's 40-number observation (28 Env features + the previous normalised
action) to a normalised action in [-1, 1]^12, deterministically. Sources (`load_policy`):

    'open-loop'          the fixed open-loop trot (decoder.OPEN_LOOP_TROT), the baseline
    RUN_DIR/             a `./nermo train` output: model.zip + vecnormalize.pkl (SB3, pickle)
                         or, without model.zip, policy.npz (weights only)
    FILE.zip             an SB3 PPO zip; its normalisation statistics are looked up next
                         to it (vecnormalize.pkl, or the checkpoint's *_vecnormalize_N_steps.pkl)
    FILE.npz             the weights-only export (`./nermo export`): MLP arrays + obs
                         normalisation mean/var/clip; loads with numpy only, no pickle

A run also writes train_state.npz (TrainState): the whole network (actor, critic, log std)
and the observation statistics with their count, as plain arrays. It is what `--init-from`
copies, so a curriculum stage can start from a shipped policy directory (no pickles there)
exactly as from the run directory it was copied from.

SECURITY: SB3 zip files and vecnormalize.pkl are Python pickles (cloudpickle inside the
zip, pickle for the statistics): loading one can run arbitrary code. Load them only from
paths you named yourself; nothing here searches for or downloads policies. The .npz
export is loaded with numpy.load(allow_pickle=False).

Every problem raises PolicyFileError with one line naming the file and what was expected.
This module imports numpy (and the project's numpy-only modules); SB3/torch are imported when an
SB3 file is loaded.
"""
from __future__ import annotations

import json
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nermo_policy.decoder import ACTION_SIZE, OPEN_LOOP_TROT, ActionBounds, ActionBoundsError
from nermo_policy.protocol import FEATURE_SIZE, OBS_SIZE  # noqa: F401  (the env's observation; re-exported)

MODEL_FILE = "model.zip"
VECNORM_FILE = "vecnormalize.pkl"
NPZ_FILE = "policy.npz"
CONFIG_FILE = "config.yaml"
CHECKPOINTS_DIR = "checkpoints"           # RUN/checkpoints/model_<N>_steps.zip: the run's config.yaml is in RUN
NPZ_FORMAT = "nermo-policy-mlp-v1"
TRAIN_STATE_FILE = "train_state.npz"
TRAIN_STATE_FORMAT = "nermo-train-state-v1"
_PARAM = "param/"                             # prefix of the network's arrays in a train_state.npz


def _relu(x):
    return np.maximum(x, 0.0)


ACTIVATIONS = {"tanh": np.tanh, "relu": _relu}   # module-level functions: a policy pickles (eval --workers)


class PolicyFileError(ValueError):
    """A policy path that is missing, corrupt or does not fit the env (one line)."""


@dataclass
class ObsNorm:
    """VecNormalize's observation normalisation: clip((obs - mean) / sqrt(var + eps), -clip, clip)."""
    mean: np.ndarray
    var: np.ndarray
    clip: float
    epsilon: float

    def __call__(self, obs) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float64)
        return np.clip((o - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip, self.clip)


class Policy:
    """obs (40,) -> normalised action (12,) in [-1, 1]; a batch (N, 40) -> (N, 12), row by row,
    each row exactly what it gives alone (a vectorised env's observations)."""
    kind = "abstract"
    source = ""

    def act(self, obs) -> np.ndarray:
        o = np.asarray(obs)
        if o.ndim == 2:
            return np.stack([self._act_one(row) for row in o])
        return self._act_one(o)

    def _act_one(self, obs) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def describe(self) -> str:
        return f"{self.kind} policy {self.source}"


class OpenLoopPolicy(Policy):
    """The baseline: the same open-loop trot every stride, whatever the observation."""
    kind = "open-loop"
    source = "decoder.OPEN_LOOP_TROT"

    def __init__(self, bounds: ActionBounds | None = None):
        self.action = (bounds or ActionBounds.load()).to_normalised(OPEN_LOOP_TROT.as_vector()).astype(np.float32)

    def _act_one(self, obs) -> np.ndarray:
        return self.action.copy()


class NumpyMlpPolicy(Policy):
    """The deterministic actor of an SB3 MlpPolicy in numpy: normalise, hidden layers, mean."""
    kind = "npz"

    def __init__(self, weights, biases, activation: str, obs_norm: ObsNorm | None, source: str = ""):
        if activation not in ACTIVATIONS:
            raise PolicyFileError(f"{source}: unknown activation {activation!r}; supported: {', '.join(ACTIVATIONS)}")
        self.weights = [np.asarray(w, dtype=np.float64) for w in weights]
        self.biases = [np.asarray(b, dtype=np.float64) for b in biases]
        self.activation = activation
        self._act = ACTIVATIONS[activation]
        self.obs_norm = obs_norm
        self.source = source

    @property
    def obs_size(self) -> int:
        return self.weights[0].shape[1]

    @property
    def action_size(self) -> int:
        return self.weights[-1].shape[0]

    def _act_one(self, obs) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float64).reshape(-1)
        if self.obs_norm is not None:
            x = self.obs_norm(x)
        for w, b in zip(self.weights[:-1], self.biases[:-1]):
            x = self._act(w @ x + b)
        a = self.weights[-1] @ x + self.biases[-1]
        return np.clip(a, -1.0, 1.0).astype(np.float32)


class Sb3Policy(Policy):
    """An SB3 PPO model + its VecNormalize observation statistics, deterministic actions.
    Pickled (eval --workers) by reference: the files it was loaded from (`source`, `stats`),
    loaded again in the other process: the same weights, the same actions."""
    kind = "sb3"

    def __init__(self, model, obs_norm: ObsNorm | None, source: str = "", stats: "str | None" = None):
        self.model = model
        self.obs_norm = obs_norm
        self.source = source
        self.stats = stats

    def __reduce__(self):
        if not Path(self.source).is_file() or (self.obs_norm is not None and self.stats is None):
            raise TypeError(f"{self.source!r}: an SB3 policy not loaded from its files cannot be sent to another process")
        return load_sb3_zip, (self.source, self.stats)

    def _act_one(self, obs) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32).reshape(-1)
        if self.obs_norm is not None:
            x = self.obs_norm(x).astype(np.float32)
        action, _ = self.model.predict(x, deterministic=True)
        return np.asarray(action, dtype=np.float32).reshape(-1)


# ---------------------------------------------------------------------------- loading
def _check_sizes(path, obs_size, action_size, want_obs=OBS_SIZE, want_act=ACTION_SIZE):
    if obs_size != want_obs or action_size != want_act:
        raise PolicyFileError(f"{path}: policy has observation size {obs_size} and action size {action_size}; "
                              f"NermoTerrain-v0 needs {want_obs} and {want_act}")


def read_vecnormalize(path):
    """An SB3 vecnormalize.pkl, unpickled (trusted paths only); PolicyFileError otherwise."""
    import pickle
    path = Path(path)
    try:
        with open(path, "rb") as f:
            vn = pickle.load(f)
        vn.obs_rms
    except FileNotFoundError:
        raise PolicyFileError(f"missing normalisation statistics {path}") from None
    except Exception as exc:
        raise PolicyFileError(f"{path}: not a readable VecNormalize statistics file ({type(exc).__name__}: {exc})") from None
    return vn


def load_obs_norm(path) -> ObsNorm:
    """The observation statistics from an SB3 vecnormalize.pkl (a pickle: trusted paths only)."""
    path = Path(path)
    vn = read_vecnormalize(path)
    try:
        rms = vn.obs_rms
        norm = ObsNorm(mean=np.asarray(rms.mean, dtype=np.float64), var=np.asarray(rms.var, dtype=np.float64),
                       clip=float(vn.clip_obs), epsilon=float(vn.epsilon))
        if not getattr(vn, "norm_obs", True):
            return None
    except Exception as exc:
        raise PolicyFileError(f"{path}: not a readable VecNormalize statistics file ({type(exc).__name__}: {exc})") from None
    _check_obs_norm(path, norm)
    return norm


def _stats_for_zip(zip_path: Path) -> Path | None:
    candidates = [zip_path.with_name(VECNORM_FILE)]
    m = re.match(r"(.*)_(\d+)_steps$", zip_path.stem)
    if m:
        candidates.insert(0, zip_path.with_name(f"{m.group(1)}_vecnormalize_{m.group(2)}_steps.pkl"))
    return next((c for c in candidates if c.is_file()), None)


def run_config(run_dir: Path) -> dict | None:
    """The config.yaml of a ./nermo train run directory (None if there is none). One that is there
    but unreadable, not YAML or not a valid training config is a PolicyFileError naming it: it says
    which gait and action range the policy means, so it must not be skipped silently."""
    p = run_dir / CONFIG_FILE
    if not p.is_file():
        return None
    import yaml

    from nermo_policy.train import ConfigError, validate
    try:
        cfg = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise PolicyFileError(f"{p}: cannot read it ({exc.strerror})") from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise PolicyFileError(f"{p}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if cfg is None:
        return {}
    try:
        validate(cfg, str(p))
    except ConfigError as exc:
        raise PolicyFileError(str(exc)) from None
    return cfg


def _run_dir(source) -> Path:
    """The run directory a policy file or run directory belongs to: a checkpoint's is the one
    above its checkpoints/ folder (where ./nermo train writes the run's config.yaml)."""
    p = Path(source)
    d = p if p.is_dir() else p.parent
    if d.name == CHECKPOINTS_DIR and not (d / CONFIG_FILE).is_file() and (d.parent / CONFIG_FILE).is_file():
        return d.parent
    return d


def training_config(source) -> dict:
    """The config.yaml of the run a policy file or run directory comes from ({} if there is none)."""
    if not source or str(source) == "open-loop":
        return {}
    return run_config(_run_dir(source)) or {}


def config_gait(cfg: dict) -> str | None:
    """The footfall pattern a training config.yaml records ('gait'), None if it names none."""
    gait = (cfg or {}).get("gait")
    return gait if isinstance(gait, str) and gait else None


def trained_gait(source) -> str | None:
    """The gait a policy was trained with (the config.yaml beside it; None: open-loop or unknown).
    The decoder must run this gait: what evaluate, `./nermo up` and decoder_node give it."""
    return config_gait(training_config(source))


def config_action_bounds(cfg: dict, where: str = "config.yaml") -> ActionBounds:
    """The action bounds a training config.yaml records: the table's, with the run's own range
    ('action_bounds') if it sets one. ActionBoundsError (a ValueError) if that range is bad."""
    return ActionBounds.of((cfg or {}).get("action_bounds"), source=f"{where}: 'action_bounds'")


def trained_action_bounds(source) -> ActionBounds:
    """The action range a policy was trained with (its config.yaml; the table's if it has none):
    what its normalised action means. evaluate, the env and policy_node map its actions with it.
    ActionBoundsError (a ValueError) naming the file if its range is bad."""
    cfg = training_config(source)
    if not cfg:
        return ActionBounds.load()
    return config_action_bounds(cfg, str(_run_dir(source) / CONFIG_FILE))


def _normalises_obs(run_dir: Path) -> bool:
    cfg = run_config(run_dir)
    if cfg is None:
        return True        # unknown: assume it was trained with VecNormalize (ours always are)
    return bool((cfg.get("normalize") or {}).get("obs", True))


def load_sb3_zip(path, stats: Path | None | str = "auto") -> Sb3Policy:
    path = Path(path)
    if not path.is_file():
        raise PolicyFileError(f"no policy file {path}")
    if not zipfile.is_zipfile(path):
        raise PolicyFileError(f"{path}: not a zip file (corrupt or not an SB3 model)")
    try:
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            if "data" not in names or "policy.pth" not in names:
                raise PolicyFileError(f"{path}: zip has no SB3 'data'/'policy.pth' entries (not an SB3 model)")
            data = json.loads(z.read("data"))
    except PolicyFileError:
        raise
    except Exception as exc:
        raise PolicyFileError(f"{path}: corrupt SB3 zip ({type(exc).__name__}: {exc})") from None
    # sizes from the JSON description first, before unpickling anything
    try:
        obs_shape = data["observation_space"].get("_shape")
        act_shape = data["action_space"].get("_shape")
        sizes = (int(np.prod(obs_shape)), int(np.prod(act_shape))) if obs_shape and act_shape else None
    except (KeyError, TypeError, AttributeError, ValueError):
        sizes = None
    if sizes is not None:
        _check_sizes(path, *sizes)
    import torch
    torch.set_num_threads(1)
    from stable_baselines3 import PPO
    try:
        model = PPO.load(path, device="cpu")
    except Exception as exc:
        raise PolicyFileError(f"{path}: cannot load the SB3 PPO model ({type(exc).__name__}: {exc})") from None
    _check_sizes(path, int(np.prod(model.observation_space.shape)), int(np.prod(model.action_space.shape)))
    if stats == "auto":
        stats = _stats_for_zip(path)
        if stats is None:
            if _normalises_obs(path.parent):
                raise PolicyFileError(f"{path}: missing normalisation statistics ({VECNORM_FILE} next to it)")
            return Sb3Policy(model, None, str(path))
    obs_norm = load_obs_norm(stats) if stats is not None else None
    return Sb3Policy(model, obs_norm, str(path), None if stats is None else str(stats))


def load_npz(path) -> NumpyMlpPolicy:
    path = Path(path)
    if not path.is_file():
        raise PolicyFileError(f"no policy file {path}")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception:
        raise PolicyFileError(f"{path}: numpy cannot read it as an .npz archive; a policy .npz is made by "
                              "./nermo export") from None
    fmt = str(arrays.get("format", ""))
    if fmt != NPZ_FORMAT:
        raise PolicyFileError(f"{path}: not a {NPZ_FORMAT} file (format {fmt or 'missing'}); make one with ./nermo export")
    try:
        n = arrays["n_layers"]
        if n.shape != () or not np.issubdtype(n.dtype, np.integer) or int(n) < 1:
            raise PolicyFileError(f"{path}: n_layers must be an integer >= 1 (hidden layers + the output layer), "
                                  f"got {n.tolist()!r}")
        n = int(n)
        weights = [_numbers(path, f"w{i}", arrays[f"w{i}"], 2) for i in range(n)]
        biases = [_numbers(path, f"b{i}", arrays[f"b{i}"], 1) for i in range(n)]
        activation = str(arrays["activation"])
        norm = None
        if bool(arrays["norm_obs"]):
            norm = ObsNorm(_numbers(path, "obs_mean", arrays["obs_mean"], 1),
                           _numbers(path, "obs_var", arrays["obs_var"], 1),
                           float(arrays["clip_obs"]), float(arrays["epsilon"]))
    except KeyError as exc:
        raise PolicyFileError(f"{path}: {NPZ_FORMAT} file lacks array {exc}") from None
    except PolicyFileError:
        raise
    except (TypeError, ValueError) as exc:     # e.g. an array where a scalar belongs
        raise PolicyFileError(f"{path}: malformed {NPZ_FORMAT} file ({type(exc).__name__}: {exc})") from None
    for i in range(n):
        if i and weights[i].shape[1] != weights[i - 1].shape[0]:
            raise PolicyFileError(f"{path}: layer {i} shape {weights[i].shape} does not follow {weights[i - 1].shape} "
                                  f"(w{i} must have {weights[i - 1].shape[0]} columns)")
        if biases[i].shape != (weights[i].shape[0],):
            raise PolicyFileError(f"{path}: b{i} has shape {biases[i].shape}; w{i} {weights[i].shape} needs "
                                  f"({weights[i].shape[0]},)")
    pol = NumpyMlpPolicy(weights, biases, activation, norm, str(path))
    _check_sizes(path, pol.obs_size, pol.action_size)
    if norm is not None:
        _check_obs_norm(path, norm)
    return pol


def _numbers(path, name: str, a, ndim: int) -> np.ndarray:
    """An npz array that must be `ndim`-D, numeric and finite (NaN weights would act as 0 actions)."""
    if a.ndim != ndim or not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
        raise PolicyFileError(f"{path}: {name} must be a {ndim}-D array of numbers, got {a.dtype} of shape {a.shape}")
    if not np.isfinite(a).all():
        raise PolicyFileError(f"{path}: {name} holds {np.count_nonzero(~np.isfinite(a))} non-finite value(s); "
                              "all must be finite")
    return a.astype(np.float64)


def _check_obs_norm(path, norm: ObsNorm) -> None:
    """Observation statistics that fit the env: OBS_SIZE finite means, finite variances >= 0,
    clip > 0 and epsilon >= 0 (else the normalised observation is NaN and the policy acts on it)."""
    mean, var = np.asarray(norm.mean, dtype=np.float64), np.asarray(norm.var, dtype=np.float64)
    if mean.shape != (OBS_SIZE,) or var.shape != (OBS_SIZE,):
        raise PolicyFileError(f"{path}: normalisation statistics for {mean.size} observations (var {var.size}); "
                              f"NermoTerrain-v0 has {OBS_SIZE}")
    if not (np.isfinite(mean).all() and np.isfinite(var).all()):
        raise PolicyFileError(f"{path}: normalisation mean/var hold non-finite values; all must be finite")
    if (var < 0).any():
        i = int(np.argmax(var < 0))
        raise PolicyFileError(f"{path}: normalisation variance obs_var[{i}] = {var[i]:g} < 0; variances must be >= 0")
    if not norm.clip > 0 or not (norm.epsilon >= 0 and np.isfinite(norm.epsilon)):
        raise PolicyFileError(f"{path}: normalisation clip_obs {norm.clip!r} / epsilon {norm.epsilon!r}; need clip_obs > 0 "
                              "and a finite epsilon >= 0")


def load_policy(path) -> Policy:
    """'open-loop', a run directory, an SB3 .zip or an exported .npz -> Policy (PolicyFileError otherwise)."""
    if str(path) == "open-loop":
        return OpenLoopPolicy()
    p = Path(path)
    if p.is_dir():
        if (p / MODEL_FILE).is_file():
            stats = p / VECNORM_FILE
            if not stats.is_file():
                if _normalises_obs(p):
                    raise PolicyFileError(f"{p}: missing normalisation statistics {stats}")
                stats = None
            return load_sb3_zip(p / MODEL_FILE, stats=stats)
        if (p / NPZ_FILE).is_file():
            return load_npz(p / NPZ_FILE)
        raise PolicyFileError(f"{p}: no {MODEL_FILE} or {NPZ_FILE} in this directory (not a ./nermo train run)")
    if not p.exists():
        raise PolicyFileError(f"no policy at {p} (give a run directory, a .zip, a .npz or 'open-loop')")
    if p.suffix == ".npz":
        return load_npz(p)
    if p.suffix == ".zip":
        return load_sb3_zip(p)
    raise PolicyFileError(f"{p}: unknown policy file type {p.suffix!r}; expected a run directory, .zip, .npz or 'open-loop'")


def load_policy_checked(path) -> Policy:
    """load_policy, and the config.yaml beside it read and checked (its gait, its action range): what
    a command does before its work, so that a bad file is one PolicyFileError there, not a failure
    in the middle of the run (eval, up, the diagnostic tools)."""
    policy = load_policy(path)
    try:
        trained_action_bounds(path)
    except ActionBoundsError as exc:
        raise PolicyFileError(str(exc)) from None
    return policy


# ---------------------------------------------------------------------------- export
def export_npz(policy: Sb3Policy, out) -> Path:
    """Write the deterministic actor of an SB3 MlpPolicy + obs statistics as plain arrays."""
    import torch
    pol = policy.model.policy
    layers = [m for m in pol.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
    acts = {type(m).__name__.lower() for m in pol.mlp_extractor.policy_net if not isinstance(m, torch.nn.Linear)}
    if len(acts) > 1 or (acts and next(iter(acts)) not in ACTIVATIONS):
        raise PolicyFileError(f"{policy.source}: cannot export activation(s) {sorted(acts)}; "
                              f"supported: {', '.join(ACTIVATIONS)}")
    if getattr(pol, "squash_output", False):
        raise PolicyFileError(f"{policy.source}: squashed (tanh) outputs are not supported by the export")
    layers.append(pol.action_net)
    arrays = {"format": np.array(NPZ_FORMAT), "n_layers": np.array(len(layers)),
              "activation": np.array(next(iter(acts)) if acts else "tanh")}
    for i, m in enumerate(layers):
        arrays[f"w{i}"] = m.weight.detach().cpu().numpy().astype(np.float32)
        arrays[f"b{i}"] = m.bias.detach().cpu().numpy().astype(np.float32)
    n = policy.obs_norm
    arrays["norm_obs"] = np.array(n is not None)
    arrays["obs_mean"] = (n.mean if n is not None else np.zeros(OBS_SIZE)).astype(np.float64)
    arrays["obs_var"] = (n.var if n is not None else np.ones(OBS_SIZE)).astype(np.float64)
    arrays["clip_obs"] = np.array(n.clip if n is not None else np.inf)
    arrays["epsilon"] = np.array(n.epsilon if n is not None else 0.0)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez(out, **arrays)
    return out


# ---------------------------------------------------------------------------- train state
@dataclass
class TrainState:
    """What a curriculum stage takes over from its parent (train.init_from_run): the SB3
    policy's state_dict (actor, critic, log std) and VecNormalize's observation statistics."""
    params: dict
    obs_mean: np.ndarray
    obs_var: np.ndarray
    obs_count: float
    source: str = ""


def train_state_of(model, obs_rms, source: str = "") -> TrainState:
    """The TrainState of a live SB3 model and its VecNormalize obs_rms (a RunningMeanStd)."""
    params = {k: v.detach().cpu().numpy().copy() for k, v in model.policy.state_dict().items()}
    return TrainState(params, np.array(obs_rms.mean, dtype=np.float64), np.array(obs_rms.var, dtype=np.float64),
                      float(obs_rms.count), source)


def save_train_state(state: TrainState, out) -> Path:
    arrays = {"format": np.array(TRAIN_STATE_FORMAT), "obs_mean": state.obs_mean, "obs_var": state.obs_var,
              "obs_count": np.array(state.obs_count, dtype=np.float64)}
    arrays.update({_PARAM + k: v for k, v in state.params.items()})
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez(out, **arrays)
    return out


def load_train_state(path) -> TrainState:
    """A train_state.npz (numpy only, no pickle); PolicyFileError with one line otherwise."""
    path = Path(path)
    if not path.is_file():
        raise PolicyFileError(f"no train state file {path}")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception:
        raise PolicyFileError(f"{path}: numpy cannot read it as an .npz archive; a train state is made by "
                              "./nermo export --train-state or ./nermo train") from None
    fmt = str(arrays.get("format", ""))
    if fmt != TRAIN_STATE_FORMAT:
        raise PolicyFileError(f"{path}: not a {TRAIN_STATE_FORMAT} file (format {fmt or 'missing'})")
    try:
        mean, var, count = arrays["obs_mean"], arrays["obs_var"], float(arrays["obs_count"])
    except KeyError as exc:
        raise PolicyFileError(f"{path}: {TRAIN_STATE_FORMAT} file lacks array {exc}") from None
    if mean.shape != (OBS_SIZE,) or var.shape != (OBS_SIZE,):
        raise PolicyFileError(f"{path}: observation statistics for {mean.size} observations; "
                              f"NermoTerrain-v0 has {OBS_SIZE}")
    params = {k[len(_PARAM):]: v for k, v in arrays.items() if k.startswith(_PARAM)}
    if not params:
        raise PolicyFileError(f"{path}: {TRAIN_STATE_FORMAT} file holds no network arrays")
    return TrainState(params, mean.astype(np.float64), var.astype(np.float64), count, str(path))


def train_state_from_run(run_dir) -> TrainState:
    """The TrainState of a ./nermo train run directory: its model.zip and vecnormalize.pkl
    (pickles: trusted paths only), or its train_state.npz when those are not there (a
    shipped policy directory); PolicyFileError naming what is missing otherwise."""
    src = Path(run_dir)
    if src.is_file() and src.suffix == ".npz":
        return load_train_state(src)
    if not src.is_dir():
        raise PolicyFileError(f"{src}: no such run directory")
    zip_path, stats_path = src / MODEL_FILE, src / VECNORM_FILE
    if zip_path.is_file() and stats_path.is_file():
        import random

        import torch
        torch.set_num_threads(1)
        from stable_baselines3 import PPO
        # PPO.load reseeds Python's, numpy's and torch's global generators with the *source*
        # run's seed and draws from them; put them back, so reading a parent leaves the new
        # run's random streams to its own seed
        saved = random.getstate(), np.random.get_state(), torch.get_rng_state()
        try:
            model = PPO.load(zip_path, device="cpu")
        except Exception as exc:
            raise PolicyFileError(f"{zip_path}: cannot load the SB3 PPO model ({type(exc).__name__}: {exc})") from None
        finally:
            random.setstate(saved[0])
            np.random.set_state(saved[1])
            torch.set_rng_state(saved[2])
        return train_state_of(model, read_vecnormalize(stats_path).obs_rms, str(src))
    if (src / TRAIN_STATE_FILE).is_file():
        return load_train_state(src / TRAIN_STATE_FILE)
    have = [f for f in (MODEL_FILE, VECNORM_FILE) if (src / f).is_file()]
    raise PolicyFileError(f"{src}: needs {MODEL_FILE} + {VECNORM_FILE} (a ./nermo train run directory) or "
                          f"{TRAIN_STATE_FILE} (a shipped policy directory); it has "
                          f"{', '.join(have) if have else 'none of them'}")
