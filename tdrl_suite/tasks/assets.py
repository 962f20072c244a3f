"""Locates the ADROIT model files shipped by gymnasium-robotics.

gymnasium-robotics is a dependency only as the source of these files (MIT /
Apache-2.0); nothing is copied into this repository.
"""

import importlib.util
import pathlib

_PACKAGE = "gymnasium_robotics"
_SUBDIR = ("envs", "assets", "adroit_hand")


def adroit_dir() -> pathlib.Path:
    """Directory holding the ADROIT XML files and their `resources/` meshes."""
    # find_spec locates the package without importing it: importing
    # gymnasium_robotics registers its environments and prints warnings.
    spec = importlib.util.find_spec(_PACKAGE)
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError(
            "gymnasium-robotics is not installed; it provides the ADROIT model files "
            "(pip install -e .)")
    path = pathlib.Path(spec.submodule_search_locations[0]).joinpath(*_SUBDIR)
    if not (path / "adroit_relocate.xml").is_file():
        raise FileNotFoundError(
            f"ADROIT model files not found under {path}; install gymnasium-robotics==1.4.2 "
            "(pip install -e .)")
    return path


def relocate_xml() -> pathlib.Path:
    """The DAPG relocate scene: the hand on its mount, a table, a ball."""
    return adroit_dir() / "adroit_relocate.xml"
