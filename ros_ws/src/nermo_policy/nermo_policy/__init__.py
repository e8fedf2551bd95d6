"""Foot-polar action decoder (gait clock + leg IK), Gymnasium environment, multifunctional reward,
PPO training/evaluation and the policy node.

Importing the package registers the Gymnasium env `NermoTerrain-v0`
(kwargs: terrain=SPEC, seed, task=None, max_strides=None -> the task's 60). The env module
(MuJoCo, perception) is imported only when the env is made; decoder and reward import
numpy/yaml only.
"""
ENV_ID = "NermoTerrain-v0"


def _register() -> None:
    try:
        import gymnasium
    except ImportError:  # the decoder node does not need gymnasium
        return
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="nermo_policy.env:NermoTerrainEnv")


_register()
