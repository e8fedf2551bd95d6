"""policy_node: the thin ROS shell around a loaded policy (nermo_policy.policy_io).

    subscribes  nermo_topics.ENV_FEATURES  nermo_msgs/EnvFeatures (one per stride)
    publishes   nermo_topics.ACTION        nermo_msgs/FootPolarAction, physical units, for stride_index + 1
                nermo_topics.DIAGNOSTICS   diagnostic_msgs/DiagnosticArray, 1 Hz
    parameters  (a wrong type or value, a bad policy file: one line, exit 2)
                policy: run directory | model .zip | exported .npz | 'open-loop' (default)
                deterministic: true (the only mode of the loaded policies: the Gaussian's mean;
                                false is refused with a clear error rather than ignored)
                mode: 'run' (default) | 'train' (online PPO through the topics, below)
    mode:=train parameters  terrain (must be the sim's), steps (0: the config's), out (run
                directory; default runs/online_<terrain>_s<seed>_<time>), seed, config (a PPO
                YAML merged over the family's, as ./nermo train --config), max_strides (0: the
                config's/task's), features_timeout [s], policy (a run directory or SB3 .zip to
                continue from; 'open-loop' = start from scratch)

Observation and action go through the env's own functions (nermo_policy.protocol.observation
and policy_action), so what is trained is what runs: the 28-number Env vector of the message
(nermo_perception.features_from_msg, the env's channel/field order) + the previous
normalised action (standing before the first one, as after env.reset()). An invalid
features message (valid=false, e.g. a saturated window; or malformed or non-finite numbers)
is counted and, as in the env, observed as 28 zeros: the policy acts on it and its action
becomes the previous action. Only a policy that fails re-sends the last action.

mode:=train runs SB3 PPO (nermo_policy.train's config resolution, model and run directory)
in a background thread on nermo_policy.topic_env.TopicEnv: every step publishes the action,
waits for the next EnvFeatures, takes the reward from /odom/ground_truth and resets through
/sim/reset. It writes config.yaml first, then model.zip, vecnormalize.pkl and policy.npz when
the steps are done or on Ctrl-C (what was learned so far), as ./nermo train does.

Start:  ./nermo run nermo_policy policy_node --ros-args -p policy:=policies/ramp10
        ./nermo run nermo_policy policy_node --ros-args -p mode:=train -p terrain:=flat -p steps:=20000 \
            -p out:=runs/online_flat -p use_sim_time:=true          (docs/training.md)
"""
from __future__ import annotations

import shlex
import sys
import threading
import time
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nermo_msgs.msg import EnvFeatures, FootPolarAction
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.node import Node

import nermo_topics
from nermo_topics.log_once import LogOnce
from nermo_topics.params import param, warn_unknown_parameters
from nermo_topics.shutdown import is_shutdown, spin_then_close
from nermo_topics.startup import help_asked, init_rclpy
from nermo_perception import features_from_msg
from nermo_policy.decoder import ACTION_SIZE, STAND, ActionBounds, PolarAction
from nermo_policy.decoder_node import fill_action
from nermo_policy.policy_io import (PolicyFileError, config_action_bounds, load_policy, trained_action_bounds,
                                    trained_gait)
from nermo_policy.protocol import FEATURE_SIZE, features_usable, observation, policy_action

MODES = ("run", "train")
TRAIN_PARAMETERS = {"terrain": "flat", "steps": 0, "out": "", "seed": 0, "config": "", "max_strides": 0,
                    "features_timeout": 10.0}


class PolicyCore:
    """ROS-free: features message -> (physical action vector, features were usable); prev_action = the
    normalised action of the last answer (the next observation's tail)."""

    def __init__(self, policy, bounds: ActionBounds | None = None):
        self.policy = policy
        self.bounds = bounds or ActionBounds.load()
        self.prev_action = self.bounds.to_normalised(STAND.as_vector()).astype(np.float32)
        self.last_physical = self.bounds.to_physical(self.prev_action)
        self.have_action = False
        self.last_error = ""
        self.counts = {"features_received": 0, "features_invalid": 0, "actions_published": 0, "policy_errors": 0}

    def step(self, msg) -> tuple[np.ndarray, bool]:
        """(physical action, features were usable). As NermoTerrainEnv.step: unusable features are
        observed as zeros and still answered by the policy, whose action becomes the previous one."""
        self.counts["features_received"] += 1
        try:
            feats, valid = np.asarray(features_from_msg(msg), dtype=np.float64), bool(msg.valid)
        except Exception:            # malformed: an invalid window
            feats, valid = np.zeros(FEATURE_SIZE), False
        ok = features_usable(feats, valid)
        if not ok:
            self.counts["features_invalid"] += 1
        try:
            a = policy_action(self.policy.act(observation(feats, self.prev_action, valid)), ACTION_SIZE)
        except Exception as exc:     # the policy failed (no action the env could have taken): the last one again
            self.counts["policy_errors"] += 1
            self.last_error = f"{type(exc).__name__}: {exc}"
            return self.last_physical, ok
        self.prev_action = a.astype(np.float32)
        self.last_physical = self.bounds.to_physical(a)
        self.have_action = True
        return self.last_physical, ok


def load_to_continue(zip_path, venv, cfg: dict):
    """The SB3 model at `zip_path`, to go on training in `venv` with this run's PPO settings and
    seed. The seed must be passed: PPO.load reseeds Python's, numpy's and torch's generators and
    the env with the *saved* run's seed otherwise, and the node's `seed` would change nothing."""
    from stable_baselines3 import PPO
    return PPO.load(zip_path, env=venv, device="cpu", seed=cfg["seed"], **cfg["ppo"])


def _continue_paths(path: str):
    """(model .zip, VecNormalize .pkl or None) to continue training from a run directory or SB3 zip."""
    from nermo_policy import policy_io
    p = Path(path)
    if p.is_dir():
        z = p / policy_io.MODEL_FILE
        if not z.is_file():
            raise PolicyFileError(f"{p}: no {policy_io.MODEL_FILE} to continue training from (policy.npz holds the "
                                  "actor only, not the critic: it cannot be trained further)")
        stats = p / policy_io.VECNORM_FILE
        stats = stats if stats.is_file() else None
    elif p.suffix == ".zip":
        z, stats = p, policy_io._stats_for_zip(p)
    elif p.suffix == ".npz":
        raise PolicyFileError(f"{p}: a weights-only export cannot be trained further; give a run directory or SB3 .zip")
    else:
        raise PolicyFileError(f"no policy at {p} to continue from (give a run directory or an SB3 .zip)")
    policy_io.load_sb3_zip(z, stats=stats if stats is not None else None)   # sizes, readability (PolicyFileError)
    return z, stats


class OnlineTrainer:
    """SB3 PPO on a TopicEnv in a background thread, written as ./nermo train writes a run (no rclpy here:
    the env's link carries the messages). `stop()` makes the env's waits return and saves what was learned."""

    def __init__(self, env, cfg: dict, out: Path, *, continue_from: str | None = None, command: str | None = None,
                 log=print):
        self.env, self.cfg, self.out = env, cfg, Path(out)
        self.continue_from = continue_from
        self._continue = _continue_paths(continue_from) if continue_from else None   # PolicyFileError now
        self.command = command
        self.log = log
        self.error: BaseException | None = None
        self.saved = False
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, name="online_ppo", daemon=True)

    def start(self) -> "OnlineTrainer":
        self.thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self.env.request_stop()

    def _run(self) -> None:
        try:
            self.train()
        except BaseException as exc:          # reported by the node (one line), not a traceback in a thread
            self.error = exc

    def prepare(self) -> None:
        """Check and write the run directory (config.yaml) before anything runs."""
        from nermo_policy import policy_io, train as T
        out = self.out
        if (out / policy_io.MODEL_FILE).exists() or (out / policy_io.CONFIG_FILE).exists():
            raise T.ConfigError(f"{out} already holds a run; choose another out:=")
        out.mkdir(parents=True, exist_ok=True)
        cfg = self.cfg
        cfg["meta"]["online"] = {"mode": "train", "transport": "ROS 2 topics (nermo_policy.topic_env)",
                                 "continued_from": self.continue_from}
        p = T.write_config(cfg, out, self.command)
        text = p.read_text().replace(f"./nermo train --config {out / 'config.yaml'} --out NEW_DIR",
                                     f"{self.command or 'policy_node mode:=train'} (with -p out:=NEW_DIR)")
        p.write_text(text)

    def train(self) -> Path:
        import torch
        from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback
        from stable_baselines3.common.logger import configure
        from stable_baselines3.common.monitor import Monitor
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
        from nermo_policy import policy_io, train as T
        torch.set_num_threads(1)
        cfg, out, env = self.cfg, self.out, self.env
        (out / "monitor").mkdir(parents=True, exist_ok=True)
        vec = DummyVecEnv([lambda: Monitor(T._EpisodeKeys(env), filename=str(out / "monitor" / "env0"),
                                           info_keywords=T.EPISODE_KEYS)])
        vec.seed(cfg["seed"])
        norm = cfg["normalize"]
        if self.continue_from:
            zip_path, stats = self._continue
            if stats is not None:
                venv = VecNormalize.load(str(stats), vec)
                venv.training, venv.norm_reward = True, norm["reward"]
            else:
                venv = VecNormalize(vec, norm_obs=norm["obs"], norm_reward=norm["reward"], clip_obs=norm["clip_obs"],
                                    clip_reward=norm["clip_reward"], gamma=cfg["ppo"]["gamma"])
            model = load_to_continue(zip_path, venv, cfg)
            self.log(f"continuing from {zip_path} ({model.num_timesteps} timesteps before)")
        else:
            venv = VecNormalize(vec, norm_obs=norm["obs"], norm_reward=norm["reward"], clip_obs=norm["clip_obs"],
                                clip_reward=norm["clip_reward"], gamma=cfg["ppo"]["gamma"])
            model = T.build_model(cfg, venv)
        model.set_logger(configure(str(out / "logs"), ["csv", "tensorboard"]))
        trainer, total = self, cfg["total_timesteps"]

        class Progress(BaseCallback):
            finished = 0

            def _on_step(self) -> bool:
                for info in self.locals.get("infos", []):
                    ep = info.get("episode")
                    if ep:
                        self.finished += 1
                        trainer.log(f"episode {self.finished}: reward {ep['r']:.3f}, {ep['l']} strides, "
                                    f"ended by {info.get('reason') or ('timeout' if info.get('timeout') else 'stop')}, "
                                    f"progress {info.get('progress', float('nan')):.3f} m")
                return not trainer._stop.is_set()

            def _on_rollout_end(self) -> None:
                rs = [e["r"] for e in self.model.ep_info_buffer]
                c = env.counts
                trainer.log(f"timesteps {self.num_timesteps}/{total}: episodes {c['episodes']}, resets {c['resets']}, "
                            f"mean episode reward {np.mean(rs) if rs else float('nan'):.3f}, timeouts {c['timeouts']}, "
                            f"late steps {c['late_steps']}, invalid features {c['invalid_features']}")

        ckpt = CheckpointCallback(save_freq=max(cfg["checkpoint_every"], 1), save_path=str(out / policy_io.CHECKPOINTS_DIR),
                                  name_prefix="model", save_vecnormalize=True)
        try:
            model.learn(total_timesteps=total, callback=CallbackList([ckpt, Progress()]),
                        reset_num_timesteps=not self.continue_from)
        finally:                               # done, stopped (Ctrl-C) or failed: keep what was learned
            T.save_run(model, venv, out, norm["obs"])
            self.saved = True
            self.log(f"saved {out}/model.zip, vecnormalize.pkl, policy.npz after {model.num_timesteps} timesteps")
        return out


class PolicyNode(Node):
    def __init__(self, **kwargs):
        super().__init__("policy_node", **kwargs)
        self.policy_path = param(self, "policy", "open-loop")
        deterministic = param(self, "deterministic", True)
        mode = param(self, "mode", "run")
        self.train_parameters = {name: param(self, name, default) for name, default in TRAIN_PARAMETERS.items()}
        self.unknown_parameters = warn_unknown_parameters(self)
        if mode not in MODES:
            raise ValueError(f"parameter mode must be one of {', '.join(MODES)}, got {mode!r}")
        self.mode = mode
        self.trainer = None
        self.pub_diag = self.create_publisher(DiagnosticArray, nermo_topics.DIAGNOSTICS, 10)
        self._once = LogOnce(self.get_logger())
        if mode == "train":
            self._setup_training()
            self.create_timer(1.0, self._diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME))   # also without /clock
            return
        if not deterministic:
            raise ValueError("deterministic:=false is not supported: loaded policies act with the Gaussian's mean")
        # the policy's actions mean what they meant in training: its run's action range
        self.core = PolicyCore(load_policy(self.policy_path),    # PolicyFileError (a ValueError) on a bad file
                               trained_action_bounds(self.policy_path))
        self.pub = self.create_publisher(FootPolarAction, nermo_topics.ACTION, 10)
        self.create_subscription(EnvFeatures, nermo_topics.ENV_FEATURES, self._on_features, 10)
        self.create_timer(1.0, self._diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME))   # also without /clock
        self._latency = []
        self._max_latency = 0.0
        # the decoder must walk the gait the policy learned in (decoder_node warns when given another)
        gait = trained_gait(self.policy_path) if self.core.policy.kind != "open-loop" else None
        self.get_logger().info(f"policy_node: {self.core.policy.describe()}"
                               + (f" (trained with gait {gait}: decoder_node must run it)" if gait else "")
                               + f"; features on {nermo_topics.ENV_FEATURES}, actions on {nermo_topics.ACTION}")

    def _setup_training(self) -> None:
        """mode:=train: resolve the config (train.resolve: family YAML < config < parameters), build the
        TopicEnv and its ROS link, write config.yaml. Errors are ValueErrors (one line, exit 2)."""
        from nermo_sim.terrain import TerrainSpecError
        from nermo_policy import train as T
        from nermo_policy.topic_env import RosTopicLink, TopicEnv
        p = self.train_parameters              # types checked by params.param
        if p["steps"] < 0 or p["max_strides"] < 0:
            raise ValueError("parameters steps and max_strides must be >= 0 (0: the config's)")
        timeout = p["features_timeout"]
        if not timeout > 0:
            raise ValueError(f"parameter features_timeout must be > 0 s, got {timeout!r}")
        policy = self.policy_path
        continue_from = None if policy in ("", "open-loop") else policy
        gait = None                  # None: the config's, else the task file's (train.resolve)
        if continue_from:            # the run goes on in the gait its policy was trained with
            gait = trained_gait(continue_from)
            theirs = (T.read_yaml(p["config"]) if p["config"] else {}).get("gait")
            if gait is not None and theirs is not None and theirs != gait:
                raise ValueError(f"policy {continue_from} was trained with gait {gait}; the config's is {theirs}: "
                                 "set the config's 'gait' to the policy's (or leave it out)")
        try:
            cfg = T.resolve(str(p["terrain"]), p["config"] or None, seed=int(p["seed"]), gait=gait,
                            total_timesteps=p["steps"] or None, max_strides=p["max_strides"] or None, n_envs=1)
        except TerrainSpecError as exc:
            raise ValueError(f"parameter terrain: {exc}") from None
        if cfg["terrain_mix"] is not None:
            raise ValueError("the config's terrain_mix is for ./nermo train (in-process envs); online training "
                             "learns on the one terrain the sim node runs: set terrain_mix: null")
        if cfg["init_from"] or cfg["policy"]["reset_log_std"] is not None:
            # the online trainer builds its model or continues policy:= as it is; a curriculum
            # stage's copy of a parent (init_from, its noise restart) is ./nermo train's
            raise ValueError("the config's init_from / policy.reset_log_std are for ./nermo train; online training "
                             "starts from scratch or continues a run as it is with policy:=RUN_DIR: set init_from: "
                             "null and reset_log_std: null")
        slug = "".join(c if c.isalnum() or c in "._-" else "_" for c in cfg["terrain"])
        out = Path(p["out"]) if p["out"] else Path("runs") / f"online_{slug}_s{cfg['seed']}_{time.strftime('%Y%m%d-%H%M%S')}"
        bounds = config_action_bounds(cfg)
        if continue_from:            # SB3 continues the policy as it is: its actions must keep their meaning
            theirs = trained_action_bounds(continue_from)
            if not theirs.same_range(bounds):
                raise ValueError(f"policy {continue_from} was trained with the action range "
                                 f"{theirs.ranges()}; the config's is {cfg['action_bounds']}: "
                                 "set the config's 'action_bounds' to the policy's")
        env = TopicEnv(cfg["terrain"], seed=cfg["seed"], task=T.task_of(cfg), max_strides=cfg["max_strides"],
                       features_timeout=timeout, action_bounds=bounds)
        self.link = RosTopicLink(self, env)
        command = "./nermo run nermo_policy policy_node --ros-args " + shlex.join(
            a for a in sys.argv[1:] if a != "--ros-args")
        self.trainer = OnlineTrainer(env, cfg, out, continue_from=continue_from, command=command,
                                     log=lambda text: self.get_logger().info(text))
        self.trainer.prepare()
        self.get_logger().info(
            f"policy_node mode:=train: PPO on {cfg['terrain']} through {nermo_topics.ACTION} / "
            f"{nermo_topics.ENV_FEATURES} / {nermo_topics.ODOM_GROUND_TRUTH} / {nermo_topics.RESET_SIMULATION}, "
            f"{cfg['total_timesteps']} steps, n_steps {cfg['ppo']['n_steps']}, seed {cfg['seed']}, "
            f"max_strides {env.max_strides}, -> {out}" + (f" (continuing {continue_from})" if continue_from else "")
            + (f"; gait {cfg['gait']}: decoder_node must run it" if cfg["gait"] else ""))

    def _on_features(self, msg: EnvFeatures) -> None:
        t0 = time.perf_counter()
        try:
            errors = self.core.counts["policy_errors"]
            physical, ok = self.core.step(msg)
            if self.core.counts["policy_errors"] > errors:
                self._once("policy", f"the policy failed ({self.core.last_error}): re-sent the last action "
                           "(counted; further ones silently)")
            elif not ok:
                self._once("invalid", f"invalid features for stride {getattr(msg, 'stride_index', '?')} "
                           f"({getattr(msg, 'invalid_reason', '') or 'non-finite/malformed'}): the policy acted on "
                           "zero features, as in training (counted; further ones silently)")
            out = fill_action(FootPolarAction(), PolarAction.from_vector(physical), (int(msg.stride_index) + 1) & 0xFFFFFFFF)
            out.header.stamp = self.get_clock().now().to_msg()
            self.pub.publish(out)
            self.core.counts["actions_published"] += 1
        except Exception as exc:      # never die on a message
            self.core.counts["policy_errors"] += 1
            self._once("error", f"failed to answer a features message: {type(exc).__name__}: {exc} (counted)")
            return
        dt = (time.perf_counter() - t0) * 1e3
        self._latency.append(dt)
        self._max_latency = max(self._max_latency, dt)

    def diagnostics_values(self) -> dict:
        if self.trainer is not None:
            vals = dict(self.trainer.env.counts)
            vals["out"] = str(self.trainer.out)
            return vals
        lat = self._latency[-100:]
        vals = dict(self.core.counts)
        vals.update({"policy": self.core.policy.describe(),
                     "latency_ms_mean": f"{np.mean(lat):.3f}" if lat else "nan",
                     "latency_ms_max": f"{self._max_latency:.3f}"})
        return vals

    def _diagnostics(self) -> None:
        st = DiagnosticStatus()
        st.name = "nermo_policy: policy_node"
        st.hardware_id = "nermo"
        if self.trainer is not None:
            c = self.trainer.env.counts
            st.level = DiagnosticStatus.WARN if c["timeouts"] else DiagnosticStatus.OK
            st.message = (f"training: {c['steps']} steps, {c['episodes']} episodes"
                          + (f", {c['timeouts']} feature timeouts" if c["timeouts"] else ""))
        else:
            c = self.core.counts
            if c["features_invalid"] or c["policy_errors"]:
                st.level = DiagnosticStatus.WARN
                st.message = "invalid features (acted on zeros, as in training) or policy errors (last action re-sent) seen"
            elif not c["features_received"]:
                st.level, st.message = DiagnosticStatus.OK, "waiting for the first features"
            else:
                st.level, st.message = DiagnosticStatus.OK, "acting"
        st.values = [KeyValue(key=k, value=str(v)) for k, v in self.diagnostics_values().items()]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [st]
        try:
            self.pub_diag.publish(arr)
        except Exception:          # context shut down (Ctrl-C) while training saves
            pass


def _spin_training(node: PolicyNode) -> int:
    """Spin the node in this thread while PPO runs in the trainer's; Ctrl-C stops and saves."""
    from rclpy.executors import SingleThreadedExecutor
    trainer = node.trainer
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    trainer.start()
    interrupted = False
    try:
        while trainer.thread.is_alive():
            executor.spin_once(timeout_sec=0.1)
    except BaseException as exc:            # noqa: B036 - Ctrl-C is one of the stops (is_shutdown)
        if not is_shutdown(exc, node.context):
            raise
        interrupted = True
        print("policy_node: interrupted: stopping the training and saving what was learned", file=sys.stderr, flush=True)
    finally:
        if interrupted:
            trainer.stop()
        trainer.thread.join(timeout=120)
        executor.shutdown(timeout_sec=1.0)
    from nermo_policy.topic_env import TopicEnvError
    if trainer.error is not None and not isinstance(trainer.error, KeyboardInterrupt):
        err = trainer.error
        what = str(err) if isinstance(err, (TopicEnvError, ValueError)) else f"{type(err).__name__}: {err}"
        print(f"policy_node: training failed: {what}" + (" (what was learned is saved)" if trainer.saved else ""),
              file=sys.stderr, flush=True)
        if not isinstance(err, (TopicEnvError, ValueError)):
            import traceback
            traceback.print_exception(err, file=sys.stderr)
        return 1
    print(f"policy_node: training {'stopped' if interrupted else 'done'}; run directory {trainer.out}", flush=True)
    return 0


def main(args=None) -> int:
    if help_asked(args, "policy_node", __doc__):
        return 0
    if not init_rclpy(args, "policy_node"):
        return 2
    try:
        node = PolicyNode()
    except (ValueError, ParameterException) as exc:      # bad parameters or policy file: one line, not a traceback
        print(f"policy_node: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    if node.trainer is not None:
        try:
            return _spin_training(node)
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
    return spin_then_close(node)


if __name__ == "__main__":
    sys.exit(main())
