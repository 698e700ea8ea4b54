"""The scenes shipped with namo (the paper's environments), found by name.

Scene files live in ``namo_cli/scenes/data/``. The evaluation environments ``a``..``f``
and the realistic ones ``A``..``C`` differ only by case, so their files carry a prefix
(``eval_a.yaml``, ``realistic_A.yaml``): a clone on a case-insensitive file system
(macOS, Windows) must not merge them. The building-scale floor plans of Table IV are in
``data/buildings/`` (:data:`BUILDING_SCENES`, the set ``buildings``). ``resolve_scene``
accepts a shipped scene's name or a path to a scene file anywhere, or a member of a
seeded layout family (:mod:`namo_cli.scenes.families`: ``borderline_007``,
``doorways_s3_012``); a family's name alone (``borderline``), or ``buildings``, stands for
its benchmark set in ``benchmark --envs`` (:func:`expand_scene_sets`).
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from pathlib import Path

from namo_cli.errors import SceneError
from namo_cli.scenes.families import FAMILIES, scene_from_family_name, set_scene_names
from namo_cli.scenes.scene import Scene, load_scene_file

#: The paper's environments (scene name -> file), in the order the paper introduces them.
PAPER_SCENES: dict[str, str] = {
    "train_1": "train_1.yaml",  # Fig. 5, layout 1
    "train_2": "train_2.yaml",  # Fig. 5, layout 1, start and goal swapped
    "train_3": "train_3.yaml",  # Fig. 5, layout 2
    "train_4": "train_4.yaml",  # Fig. 5, layout 2, start and goal swapped
    "pybullet_1": "pybullet_1.yaml",  # Fig. 4, left
    "pybullet_2": "pybullet_2.yaml",  # Fig. 4, right
    "a": "eval_a.yaml",  # Fig. 8 / Table II
    "b": "eval_b.yaml",
    "c": "eval_c.yaml",
    "d": "eval_d.yaml",
    "e": "eval_e.yaml",
    "f": "eval_f.yaml",
    "A": "realistic_A.yaml",  # Fig. 9 / Table III
    "B": "realistic_B.yaml",
    "C": "realistic_C.yaml",
}

#: Building-scale floor plans (Table IV, beyond the paper): namosim's MIT-licensed
#: scenarios converted by ``namo import-scene`` (``data/buildings/README.md`` says from
#: which file and how). ``willow_garage_center_small`` and the ``intersections`` scenarios
#: are held out of every shipped set.
BUILDING_SCENES: dict[str, str] = {
    "citi_ing": "buildings/citi_ing.yaml",  # SLAM map of a lab floor, 2 movables
    "citi_full": "buildings/citi_full.yaml",  # the whole floor, 2 movables
    "willow_multi_shape": "buildings/willow_multi_shape.yaml",  # 19 polygon movables
    "citi_lab": "buildings/citi_lab.yaml",  # 22.5 x 22.4 m, 28 boxes
}

#: Named sets of shipped scenes, for ``benchmark --envs``.
SCENE_SETS: dict[str, tuple[str, ...]] = {"buildings": tuple(BUILDING_SCENES)}


def scene_data_dir() -> Path:
    """The package directory holding the shipped scene files."""
    return Path(str(resources.files("namo_cli.scenes") / "data"))


def shipped_scene_names() -> list[str]:
    """Names of the shipped scenes, in the paper's order."""
    return list(PAPER_SCENES)


def scenes_of_kind(kind: str) -> list[str]:
    """Shipped scene names of one kind (``training``, ``evaluation``, ...)."""
    return [n for n in PAPER_SCENES if resolve_scene(n).kind == kind]


def resolve_scene(name_or_path: str) -> Scene:
    """A shipped scene by name, or a scene file by path.

    Raises:
        SceneError: Unknown name (the message lists the known ones) or a bad file.
    """
    if name_or_path in PAPER_SCENES:
        return load_scene_file(scene_data_dir() / PAPER_SCENES[name_or_path])
    if name_or_path in BUILDING_SCENES:
        return load_scene_file(scene_data_dir() / BUILDING_SCENES[name_or_path])
    family = _family_scene(name_or_path)
    if family is not None:
        return family
    candidate = Path(name_or_path)
    if candidate.suffix in {".yaml", ".yml"} or candidate.is_file():
        return load_scene_file(candidate)
    known = ", ".join([*PAPER_SCENES, *BUILDING_SCENES])
    raise SceneError(
        f"unknown scene '{name_or_path}' (known: {known}; a layout family member such as "
        f"{next(iter(FAMILIES))}_007; or a scene file path, e.g. one written by "
        "`namo scene new` or `namo import-scene`)"
    )


@lru_cache(maxsize=1024)
def _family_scene(name: str) -> Scene | None:
    # Drawing a family member costs 10-90 ms: a benchmark resolves each name many times.
    return scene_from_family_name(name)


def expand_scene_sets(names: list[str]) -> list[str]:
    """``names`` with every layout-family name (``borderline``) replaced by the names of
    its benchmark set (``borderline_000`` ...), and every named set (``buildings``) by its
    scenes, in order."""
    out: list[str] = []
    for name in names:
        if name in FAMILIES:
            out.extend(set_scene_names(name))
        else:
            out.extend(SCENE_SETS.get(name, (name,)))
    return out
