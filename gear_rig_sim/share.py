"""The package's share folder: ``config/`` (the parameter sets and scenarios) and ``launch/``.

In a checkout (a clone, or the editable install the scripts make) it is the repository root
beside the sources. An installed package carries them as ``data_files`` (setup.py) under
``<prefix>/share/gear_rig_sim``: ``sys.prefix`` for pip, and for colcon its install prefix,
which ament_index finds through ``AMENT_PREFIX_PATH`` (the rule of
``get_package_share_directory``) and which is also the prefix the package's own
``lib/pythonX.Y/site-packages`` sits in.
"""

from __future__ import annotations

import os
import sys
from functools import cache
from pathlib import Path

from gear_rig_sim.errors import ConfigError

PACKAGE = "gear_rig_sim"


def _candidates() -> list[Path]:
    here = Path(__file__).resolve().parent
    found = [here.parent]  # a checkout: config/ and package.xml beside gear_rig_sim/
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes += [Path(sys.prefix)]
    if len(here.parents) >= 4 and here.parent.name == "site-packages":  # <prefix>/lib/pythonX.Y/site-packages/
        prefixes.append(here.parents[3])
    found += [prefix / "share" / PACKAGE for prefix in prefixes]
    return found


@cache
def share_folder() -> Path:
    """The folder that holds ``config/gear_rig.yaml``.

    Raises:
        ConfigError: no such folder (a broken install).
    """
    for folder in _candidates():
        if (folder / "config" / "gear_rig.yaml").is_file():
            return folder
    looked = ", ".join(str(folder) for folder in _candidates())
    raise ConfigError("share", f"the package's config/ is not installed (looked in {looked})")


def config_file(*parts: str) -> Path:
    """A file of the package's ``config/`` (``config_file("scenarios", "diagnosis.yaml")``)."""
    return share_folder().joinpath("config", *parts)


__all__ = ["config_file", "share_folder"]
