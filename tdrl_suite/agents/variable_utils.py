"""How actors get a learner's parameters: a served copy and the client that pulls it."""

from collections.abc import Mapping, Sequence

import numpy as np

from tdrl_suite.agents import interfaces


class StaticVariableSource(interfaces.VariableSource):
    """Serves the variables last given to it: the copy a remote actor receives."""

    def __init__(self, variables: Mapping | None = None):
        self._variables = dict(variables or {})

    def set(self, variables: Mapping):
        self._variables = dict(variables)

    def get_variables(self, names):
        missing = [name for name in names if name not in self._variables]
        if missing:
            raise ValueError(f"no variables {missing}; have {sorted(self._variables)}")
        return [self._variables[name] for name in names]


class VariableClient:
    """An actor's handle on a variable source; holds a NumPy copy of what it pulled."""

    def __init__(self, source: interfaces.VariableSource, names: Sequence[str] = ("policy",)):
        self._source = source
        self._names = tuple(names)
        self._variables = None
        self._version = -1

    def update(self, wait: bool = False):
        """Pulls the variables (always synchronously: sources here are local copies)."""
        del wait
        version, *values = self._source.get_variables(("version",) + self._names)
        self._version = int(version)
        self._variables = {
            name: _to_numpy(value) for name, value in zip(self._names, values)
        }

    @property
    def params(self) -> dict:
        if self._variables is None:
            self.update()
        return self._variables

    @property
    def version(self) -> int:
        if self._variables is None:
            self.update()
        return self._version


def _to_numpy(tree):
    if isinstance(tree, Mapping):
        return {key: _to_numpy(value) for key, value in tree.items()}
    return np.asarray(tree)
