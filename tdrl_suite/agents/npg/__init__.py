"""Natural policy gradient (mjrl's NPG) as an actor/learner pair in JAX.

Names load on first use (PEP 562), so an actor process that needs only
``acting`` never imports JAX: it starts in about a second instead of three.
"""

import importlib

_EXPORTS = {
    "NPGActor": "acting",
    "NPGActorFactory": "acting",
    "ScriptedActor": "acting",
    "ScriptedActorFactory": "acting",
    "behaviour_cloning": "dapg",
    "record_demonstrations": "dapg",
    "policy_forward": "acting",
    "NPGBuilder": "builder",
    "policy_sizes": "builder",
    "train": "builder",
    "NPGConfig": "config",
    "DART_DAPG": "config",
    "DMC_NPG": "config",
    "DMC_RECIPES": "config",
    "PAPER_NPG": "config",
    "PAPER_TDRL": "config",
    "RECIPES": "config",
    "recipe": "config",
    "UpdateConfig": "learning",
    "LearnerState": "learning",
    "NPGLearner": "learning",
    "NPGNetworks": "networks",
    "make_networks": "networks",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
