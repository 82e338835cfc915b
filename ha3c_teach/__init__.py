"""ha3c_teach: a didactic reimplementation of HA3C, Historical Augmentation Aided
Actor-Critic, with the toy MDPs of its appendix.

Importing the package registers the toy environments with Gymnasium:
``ha3c_teach/Fibonacci-v0``, ``ha3c_teach/Polynomial-v0``, ``ha3c_teach/Newton-v0``.
"""
from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

_TOYS = {
    "ha3c_teach/Fibonacci-v0": "ha3c_teach.toys.fibonacci:FibonacciEnv",
    "ha3c_teach/Polynomial-v0": "ha3c_teach.toys.polynomial:PolynomialEnv",
    "ha3c_teach/Newton-v0": "ha3c_teach.toys.newton:NewtonEnv",
}
for _id, _entry in _TOYS.items():
    if _id not in registry:
        register(id=_id, entry_point=_entry)

from .config import PRESETS, Config, make_config  # noqa: E402
from .agent import HA3C  # noqa: E402

__all__ = ["Config", "make_config", "PRESETS", "HA3C"]
