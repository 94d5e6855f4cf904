"""BBComponent: a concrete typed schema deriving from UsdGeomXform, with a category token."""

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
EXPECTED = {
    S.ATTR_CATEGORY: (Sdf.ValueTypeNames.Token, None),
    S.ATTR_SIZE: (Sdf.ValueTypeNames.Float3, Gf.Vec3f(0, 0, 0)),
    S.ATTR_BOX_INDEX: (Sdf.ValueTypeNames.Int, -1),
    S.ATTR_FLOATING: (Sdf.ValueTypeNames.Bool, False),
}


@pytest.fixture
def definition():
    d = Usd.SchemaRegistry().FindConcretePrimDefinition(S.COMPONENT_TYPE)
    assert d is not None, "BBComponent has no prim definition: plugin not registered?"
    return d


@pytest.fixture
def stage():
    # Held by pytest for the test's duration: a prim of a collected stage expires.
    return Usd.Stage.CreateInMemory()


@pytest.fixture
def prim(stage):
    stage.DefinePrim("/Building", S.BUILDING_TYPE)
    return stage.DefinePrim("/Building/Wall_0000", S.COMPONENT_TYPE)


def test_tftype_is_concrete_and_derives_from_xform():
    t = Tf.Type.FindByName(S.COMPONENT_TFTYPE)
    assert not t.isUnknown
    assert t.IsA(Tf.Type.FindByName("UsdGeomXform"))
    assert Usd.SchemaRegistry.GetConcreteSchemaTypeName(t) == S.COMPONENT_TYPE
    assert Usd.SchemaRegistry.GetSchemaKind(t) == Usd.SchemaKind.ConcreteTyped


def test_declares_exactly_its_properties(definition):
    xform = Usd.SchemaRegistry().FindConcretePrimDefinition("Xform")
    own = set(definition.GetPropertyNames()) - set(xform.GetPropertyNames())
    assert own == set(S.SCHEMA_PROPERTIES[S.COMPONENT_TYPE]) == set(EXPECTED)
    assert set(xform.GetPropertyNames()) <= set(definition.GetPropertyNames())


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_property_type_fallback_and_doc(definition, name):
    type_name, fallback = EXPECTED[name]
    attr = definition.GetAttributeDefinition(name)
    assert attr, name
    assert attr.GetTypeName() == type_name
    assert attr.GetVariability() == Sdf.VariabilityVarying
    assert definition.GetAttributeFallbackValue(name) == fallback
    assert definition.GetPropertyDocumentation(name).strip()


def test_category_allowed_tokens_are_the_13(definition):
    allowed = definition.GetPropertyMetadata(S.ATTR_CATEGORY, "allowedTokens")
    assert list(allowed) == THE_13
    assert list(CATEGORIES) == THE_13  # the data model's, which the tensors index


def test_category_allowed_tokens_visible_on_prim(prim):
    attr = prim.GetAttribute(S.ATTR_CATEGORY)
    assert attr.IsDefined() and not attr.IsCustom()
    assert list(attr.GetMetadata("allowedTokens")) == THE_13
    assert attr.Get() is None  # no fallback: a component must say what it is
    assert attr.Set("window")
    assert attr.Get() == "window"


def test_prim_is_an_xform_with_its_own_transform(prim):
    assert prim.IsA(UsdGeom.Xformable) and prim.IsA(UsdGeom.Xform)
    parent = UsdGeom.Xformable(prim.GetParent())
    parent.AddTranslateOp().Set(Gf.Vec3d(10, 0, 0))
    UsdGeom.Xformable(prim).AddTranslateOp().Set(Gf.Vec3d(0, 5, 0))
    m = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
    assert m.ExtractTranslation() == Gf.Vec3d(10, 5, 0)


def test_fallbacks_on_prim(prim):
    assert prim.GetAttribute(S.ATTR_BOX_INDEX).Get() == -1
    assert prim.GetAttribute(S.ATTR_FLOATING).Get() is False
    assert prim.GetAttribute(S.ATTR_SIZE).Get() == Gf.Vec3f(0, 0, 0)
    for name in EXPECTED:
        assert not prim.GetAttribute(name).HasAuthoredValue(), name


def test_size_is_float3(prim):
    attr = prim.GetAttribute(S.ATTR_SIZE)
    assert attr.Set(Gf.Vec3f(4.0, 0.2, 3.0))
    assert attr.Get() == Gf.Vec3f(4.0, 0.2, 3.0)
    assert attr.GetTypeName() == Sdf.ValueTypeNames.Float3
