"""The five bb-usd schemas, one table: what each declares (type, fallback, documentation), that a
prim shows its properties as schema properties (applied, for the API schemas), and that authored
values round-trip through usda. Then what only one schema has: the category and face tokens,
the attachment relationship, the inherited Xform properties."""

from dataclasses import dataclass, field

import pytest
from pxr import Gf, Sdf, Tf, Usd, UsdGeom

import bb_usd  # noqa: F401  (registers the schema plugin before any USD use)
from bb_usd.layout import CATEGORIES
from bb_usd.usd import schemas as S

THE_13 = [
    "accessory",
    "awning",
    "balcony",
    "chimney",
    "door",
    "floor",
    "pillar",
    "pipe",
    "railing",
    "roof",
    "stair",
    "wall",
    "window",
]
FACES = ["+x", "-x", "+y", "-y", "top", "bottom"]
T = Sdf.ValueTypeNames


@dataclass(frozen=True)
class Schema:
    name: str
    tftype: str
    typed: bool
    attributes: dict  # name: (value type, fallback)
    authored: dict  # name: a value to author and read back
    prim: str  # the test prim: of this type, or the component the API is applied to
    relationships: tuple[str, ...] = field(default=())


SCHEMAS = [
    Schema(
        S.BUILDING_TYPE,
        S.BUILDING_TFTYPE,
        True,
        {
            S.ATTR_PROMPT: (T.String, ""),
            S.ATTR_SEED: (T.Int, 0),
            S.ATTR_GENERATOR: (T.String, ""),
            S.ATTR_SCALE: (T.Float, 1.0),
            S.ATTR_STOREYS: (T.Int, 0),
        },
        {S.ATTR_PROMPT: "a red brick house", S.ATTR_SEED: 7, S.ATTR_STOREYS: 3},
        "/Building",
    ),
    Schema(
        S.COMPONENT_TYPE,
        S.COMPONENT_TFTYPE,
        True,
        {
            S.ATTR_CATEGORY: (T.Token, None),
            S.ATTR_SIZE: (T.Float3, Gf.Vec3f(0, 0, 0)),
            S.ATTR_BOX_INDEX: (T.Int, -1),
            S.ATTR_FLOATING: (T.Bool, False),
        },
        {S.ATTR_CATEGORY: "window", S.ATTR_SIZE: Gf.Vec3f(4.0, 0.2, 3.0), S.ATTR_BOX_INDEX: 12},
        "/Building/Wall_0000",
    ),
    Schema(
        S.STYLE_API,
        S.STYLE_API_TFTYPE,
        False,
        {
            S.ATTR_STYLE_FAMILY: (T.String, ""),
            S.ATTR_STYLE_MATERIAL: (T.String, ""),
            S.ATTR_STYLE_SOURCE: (T.String, ""),
            S.ATTR_STYLE_RATIONALE: (T.String, ""),
        },
        {S.ATTR_STYLE_FAMILY: "victorian", S.ATTR_STYLE_SOURCE: S.STYLE_SOURCE_USER},
        "/Building/Wall_0000",
    ),
    Schema(
        S.ATTACHMENT_API,
        S.ATTACHMENT_API_TFTYPE,
        False,
        {S.ATTR_ATTACHMENT_FACE: (T.Token, None), S.ATTR_ATTACHMENT_UV: (T.Float2, Gf.Vec2f(0, 0))},
        {S.ATTR_ATTACHMENT_FACE: "+y", S.ATTR_ATTACHMENT_UV: Gf.Vec2f(0.25, 0.5)},
        "/Building/Wall_0000/Window_0000",
        (S.REL_ATTACHMENT_TARGET,),
    ),
    Schema(
        S.PROCEDURAL_API,
        S.PROCEDURAL_API_TFTYPE,
        False,
        {S.ATTR_PCG_ASSET: (T.String, ""), S.ATTR_PCG_INPUTS_HASH: (T.String, ""), S.ATTR_PCG_VERSION: (T.Int, 0)},
        {S.ATTR_PCG_ASSET: "roof/gable", S.ATTR_PCG_INPUTS_HASH: "0123abcd", S.ATTR_PCG_VERSION: 2},
        "/Building/Roof_0000",
    ),
]
BY_NAME = {schema.name: schema for schema in SCHEMAS}


def definition_of(schema: Schema) -> Usd.PrimDefinition:
    registry = Usd.SchemaRegistry()
    found = (registry.FindConcretePrimDefinition if schema.typed else registry.FindAppliedAPIPrimDefinition)(
        schema.name
    )
    assert found is not None, f"{schema.name} has no prim definition: plugin not registered?"
    return found


@pytest.fixture
def stage():
    # Held by pytest for the test's duration: a prim of a collected stage expires.
    return Usd.Stage.CreateInMemory()


def schema_prim(stage, schema: Schema) -> Usd.Prim:
    """A prim to test `schema` on: of its type, or a component (under its wall) to apply it to."""
    stage.DefinePrim("/Building", S.BUILDING_TYPE)
    if schema.name == S.BUILDING_TYPE:
        return stage.GetPrimAtPath("/Building")
    path = Sdf.Path(schema.prim)
    if path.GetParentPath() != Sdf.Path("/Building"):
        stage.DefinePrim(path.GetParentPath(), S.COMPONENT_TYPE)
    return stage.DefinePrim(path, S.COMPONENT_TYPE)


def _equal(got, expected) -> bool:
    return got == pytest.approx(expected) if isinstance(expected, float) else got == expected


@pytest.mark.parametrize("case", SCHEMAS, ids=[s.name for s in SCHEMAS])
def test_the_type_is_registered_with_its_kind(case: Schema):
    t = Tf.Type.FindByName(case.tftype)
    assert not t.isUnknown
    if case.typed:
        assert t.IsA(Tf.Type.FindByName("UsdGeomXform"))
        assert Usd.SchemaRegistry.GetConcreteSchemaTypeName(t) == case.name
        assert Usd.SchemaRegistry.GetSchemaKind(t) == Usd.SchemaKind.ConcreteTyped
        assert Usd.SchemaRegistry.IsConcrete(t)
    else:
        assert t.IsA(Tf.Type.FindByName("UsdAPISchemaBase"))
        assert Usd.SchemaRegistry.GetAPISchemaTypeName(t) == case.name
        assert Usd.SchemaRegistry.GetSchemaKind(t) == Usd.SchemaKind.SingleApplyAPI
        assert Usd.SchemaRegistry.IsAppliedAPISchema(t) and not Usd.SchemaRegistry.IsMultipleApplyAPISchema(t)


@pytest.mark.parametrize("case", SCHEMAS, ids=[s.name for s in SCHEMAS])
def test_the_definition_declares_exactly_its_properties(case: Schema):
    definition = definition_of(case)
    own = set(definition.GetPropertyNames())
    if case.typed:
        own -= set(Usd.SchemaRegistry().FindConcretePrimDefinition("Xform").GetPropertyNames())
    assert own == set(S.SCHEMA_PROPERTIES[case.name]) == set(case.attributes) | set(case.relationships)
    for name, (type_name, fallback) in case.attributes.items():
        attr = definition.GetAttributeDefinition(name)
        assert attr.GetTypeName() == type_name and attr.GetVariability() == Sdf.VariabilityVarying, name
        assert _equal(definition.GetAttributeFallbackValue(name), fallback), name
    for name in case.relationships:
        assert definition.GetRelationshipDefinition(name) and not definition.GetAttributeDefinition(name), name
    for name in own:
        assert definition.GetPropertyDocumentation(name).strip(), name


@pytest.mark.parametrize("case", SCHEMAS, ids=[s.name for s in SCHEMAS])
def test_a_prim_shows_the_properties_as_schema_properties_with_their_fallbacks(stage, case: Schema):
    prim = schema_prim(stage, case)
    first = next(iter(case.attributes))
    if not case.typed:  # an API schema's properties appear only once it is applied
        assert not prim.HasAPI(case.name) and not prim.GetAttribute(first).IsDefined()
        assert prim.ApplyAPI(case.name)
        assert prim.HasAPI(case.name) and prim.HasAPI(Tf.Type.FindByName(case.tftype))
        assert case.name in prim.GetAppliedSchemas()
    names = prim.GetPropertyNames()
    for name, (type_name, fallback) in case.attributes.items():
        attr = prim.GetAttribute(name)
        assert name in names and attr.IsDefined() and not attr.IsCustom(), name
        assert attr.GetTypeName() == type_name and _equal(attr.Get(), fallback) and not attr.HasAuthoredValue(), name
    for name in case.relationships:
        rel = prim.GetRelationship(name)
        assert rel.IsDefined() and not rel.IsCustom() and rel.GetTargets() == [], name
    if not case.typed:
        prim.RemoveAPI(case.name)
        assert not prim.GetAttribute(first).IsDefined()


@pytest.mark.parametrize("case", SCHEMAS, ids=[s.name for s in SCHEMAS])
def test_authored_values_round_trip_as_schema_properties(stage, case: Schema):
    prim = schema_prim(stage, case)
    if not case.typed:
        prim.ApplyAPI(case.name)
    for name, value in case.authored.items():
        assert prim.GetAttribute(name).Set(value), name
    for name in case.relationships:
        prim.GetRelationship(name).SetTargets([prim.GetParent().GetPath()])
    text = stage.GetRootLayer().ExportToString()
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.ImportFromString(text)
    back_stage = Usd.Stage.Open(layer)  # held: a prim of a collected stage expires
    back = back_stage.GetPrimAtPath(prim.GetPath())
    assert back.GetTypeName() == prim.GetTypeName() and (case.typed or back.HasAPI(case.name))
    for name, value in case.authored.items():
        assert _equal(back.GetAttribute(name).Get(), value), name
        assert not back.GetAttribute(name).IsCustom(), name
    for name in case.relationships:
        assert back.GetRelationship(name).GetTargets() == [prim.GetParent().GetPath()], name
    for name, (_, fallback) in case.attributes.items():
        if name not in case.authored:
            assert _equal(back.GetAttribute(name).Get(), fallback), name
    assert "custom " not in text  # every authored property is the schema's, not a custom one


# --- what one schema has alone -----------------------------------------------------------------


def test_the_category_tokens_are_the_13(stage):
    definition = definition_of(BY_NAME[S.COMPONENT_TYPE])
    assert list(definition.GetPropertyMetadata(S.ATTR_CATEGORY, "allowedTokens")) == THE_13
    assert list(CATEGORIES) == THE_13  # the data model's, which the tensors index
    attr = schema_prim(stage, BY_NAME[S.COMPONENT_TYPE]).GetAttribute(S.ATTR_CATEGORY)
    assert list(attr.GetMetadata("allowedTokens")) == THE_13
    assert attr.Get() is None  # no fallback: a component must say what it is


def test_the_face_tokens_are_the_six_faces(stage):
    definition = definition_of(BY_NAME[S.ATTACHMENT_API])
    assert list(definition.GetPropertyMetadata(S.ATTR_ATTACHMENT_FACE, "allowedTokens")) == FACES
    assert list(S.ATTACHMENT_FACES) == FACES
    window = schema_prim(stage, BY_NAME[S.ATTACHMENT_API])
    window.ApplyAPI(S.ATTACHMENT_API)
    face = window.GetAttribute(S.ATTR_ATTACHMENT_FACE)
    assert list(face.GetMetadata("allowedTokens")) == FACES
    assert all(face.Set(token) for token in FACES)


def test_the_typed_schemas_inherit_the_xform_properties_with_their_fallbacks():
    xform = Usd.SchemaRegistry().FindConcretePrimDefinition("Xform")
    for case in (c for c in SCHEMAS if c.typed):
        definition = definition_of(case)
        for name in xform.GetPropertyNames():
            ours, theirs = definition.GetPropertyDefinition(name), xform.GetPropertyDefinition(name)
            assert ours and ours.GetVariability() == theirs.GetVariability(), (case.name, name)
            if theirs.IsAttribute():
                assert (
                    definition.GetAttributeDefinition(name).GetTypeName()
                    == xform.GetAttributeDefinition(name).GetTypeName()
                ), (case.name, name)
                assert definition.GetAttributeFallbackValue(name) == xform.GetAttributeFallbackValue(name), name
        assert definition.GetAttributeFallbackValue("visibility") == UsdGeom.Tokens.inherited
        assert definition.GetAttributeFallbackValue("purpose") == UsdGeom.Tokens.default_


def test_typed_prims_are_xforms_that_compose_their_transforms(stage):
    building = schema_prim(stage, BY_NAME[S.BUILDING_TYPE])
    wall = schema_prim(stage, BY_NAME[S.COMPONENT_TYPE])
    for prim in (building, wall):
        assert prim.IsA(UsdGeom.Xformable) and prim.IsA(UsdGeom.Imageable) and prim.IsA(UsdGeom.Xform)
    assert building.IsA(Tf.Type.FindByName(S.BUILDING_TFTYPE))
    assert wall.GetPrimTypeInfo().GetSchemaTypeName() == S.COMPONENT_TYPE
    UsdGeom.Xformable(building).AddTranslateOp().Set(Gf.Vec3d(10, 0, 0))
    UsdGeom.Xformable(wall).AddTranslateOp().Set(Gf.Vec3d(0, 5, 0))
    world = UsdGeom.Xformable(wall).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
    assert world.ExtractTranslation() == Gf.Vec3d(10, 5, 0)
