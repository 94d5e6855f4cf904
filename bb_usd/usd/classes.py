"""Category classes: one opinion that restyles every component of a category.

Every component inherits two classes, strongest first:

1. `/_class_<category>` (e.g. `/_class_window`), empty as generated. A `style` or `material`
   selection on it (`bb-usd edit DIR --set window.style=arched`, authored in edits.usda)
   applies to every component of the category that has no opinion of its own.
2. `/_choices/<id>`: that one component's generated choices, the default selection in
   layout.usda and the planner's (with its BBStyleAPI record) in styles.usda.

So the strength order is USD's own: an opinion authored on the component itself (a user's
`--set Window_0012.style=plain`) is local and beats both inherits; the category class, first in
the inherits list, beats the generated choices; the planner's choice, in a stronger sublayer,
beats the default.

Both are root prims outside the defaultPrim on purpose: USD treats an inherit that targets a
root prim as a global class, so it survives the reference or payload that brings a building
into a city, and an opinion on `/_class_window` in a layer over city.usda restyles the windows
of every building in it.
"""

from __future__ import annotations

from pxr import Sdf, Usd

CLASS_PREFIX = "_class_"
CHOICES_PRIM = "_choices"


def class_path(category: str) -> Sdf.Path:
    return Sdf.Path.absoluteRootPath.AppendChild(f"{CLASS_PREFIX}{category}")


def choices_path(component_id: str) -> Sdf.Path:
    return Sdf.Path.absoluteRootPath.AppendChild(CHOICES_PRIM).AppendChild(component_id)


def define_classes(stage: Usd.Stage, categories: set[str]) -> None:
    """Author the class prims in the edit target: one per category, and the `_choices` root."""
    for category in sorted(categories):
        stage.CreateClassPrim(class_path(category))
    stage.CreateClassPrim(Sdf.Path.absoluteRootPath.AppendChild(CHOICES_PRIM))


def add_class_inherits(prim: Usd.Prim, category: str) -> Usd.Prim:
    """Make `prim` inherit its category's class, then its own choices; returns the choices prim,
    where its generated selections go. It is authored as a class in the edit target, not an
    over: an over that nothing defines reads as dangling (NVIDIA's asset validator fails it)."""
    inherits = prim.GetInherits()
    inherits.AddInherit(class_path(category), Usd.ListPositionBackOfPrependList)
    path = choices_path(prim.GetName())
    inherits.AddInherit(path, Usd.ListPositionBackOfPrependList)
    layer = prim.GetStage().GetEditTarget().GetLayer()
    root = layer.GetPrimAtPath(path.GetParentPath()) or Sdf.PrimSpec(layer.pseudoRoot, CHOICES_PRIM, Sdf.SpecifierClass)
    if not layer.GetPrimAtPath(path):
        Sdf.PrimSpec(root, path.name, Sdf.SpecifierClass)
    return prim.GetStage().GetPrimAtPath(path)
