"""The configuration files wildlive ships: the defaults, the onboard example, mission profiles, scenarios and the
demo's files.

They are package data, read through :mod:`importlib.resources`, so that an installed wheel run from any folder
finds them as a checkout does::

    from configs import locate, shipped

    shipped("default.yaml")                    # the path of a shipped file
    locate("herd_crossing", "scenarios")       # a shipped scenario by name
    locate("my_scene.yaml", "scenarios")       # a file of one's own, as given
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from perception.configuration import ConfigError

_FOLDER = "configs"  # how a checkout names this package's folder in relative paths, e.g. the app.profile default


def shipped(relative: str) -> Path:
    """The path of the shipped file ``relative`` to this package, e.g. ``scenarios/herd_crossing.yaml``."""
    # A wheel installs as files on disk, so a resource is a real path: the loaders take paths, and a scenario's
    # log trajectory is found relative to its file.
    return Path(files(__name__).joinpath(relative))


def shipped_names(folder: str) -> list[str]:
    """The names of the YAML files shipped in ``folder`` (``scenarios``, ``missions`` or ``demo``)."""
    return sorted(path.stem for path in shipped(folder).glob("*.yaml"))


def locate(given: Path | str, folder: str) -> Path:
    """The YAML file that ``given`` names, of the kind shipped in ``folder`` (``scenarios`` or ``missions``).

    A file that exists is itself. A bare name such as ``herd_crossing`` is the shipped file of that name. A relative
    ``configs/...`` path that names no file from the working directory is the shipped file at that place, so that
    settings written for a checkout (``app.profile: configs/missions/follow_herd.yaml``) hold anywhere. Any other
    path is returned as given, for its loader to report.
    """
    path = Path(given)
    if path.is_file():
        return path
    if len(path.parts) == 1 and not path.suffix:
        named = shipped(folder) / f"{path.name}.yaml"
        if not named.is_file():
            shipped_ones = ", ".join(shipped_names(folder))
            raise ConfigError(f"{given}: no such file, nor one of the shipped {folder} ({shipped_ones})")
        return named
    if not path.is_absolute() and len(path.parts) > 1 and path.parts[0] == _FOLDER:
        inside = shipped(Path(*path.parts[1:]).as_posix())
        if inside.is_file():
            return inside
    return path
