"""BBBuilding: a concrete typed schema deriving from UsdGeomXform."""

import pytest
from pxr import Gf, Sdf, Tf, Usd, UsdGeom

import bb_usd  # noqa: F401  (registers the schema plugin before any USD use)
from bb_usd.usd import schemas as S

EXPECTED = {
    # name: (value type, fallback)
    S.ATTR_PROMPT: (Sdf.ValueTypeNames.String, ""),
    S.ATTR_SEED: (Sdf.ValueTypeNames.Int, 0),
    S.ATTR_GENERATOR: (Sdf.ValueTypeNames.String, ""),
    S.ATTR_SCALE: (Sdf.ValueTypeNames.Float, 1.0),
    S.ATTR_STOREYS: (Sdf.ValueTypeNames.Int, 0),
}


@pytest.fixture
def definition():
    d = Usd.SchemaRegistry().FindConcretePrimDefinition(S.BUILDING_TYPE)
    assert d is not None, "BBBuilding has no prim definition: plugin not registered?"
    return d


@pytest.fixture
def stage():
    # Held by pytest for the test's duration: a prim of a collected stage expires.
    return Usd.Stage.CreateInMemory()


@pytest.fixture
def prim(stage):
    return stage.DefinePrim("/Building", S.BUILDING_TYPE)


def test_tftype_is_concrete_and_derives_from_xform():
    t = Tf.Type.FindByName(S.BUILDING_TFTYPE)
    assert not t.isUnknown
    assert t.IsA(Tf.Type.FindByName("UsdGeomXform"))
    assert Usd.SchemaRegistry.GetConcreteSchemaTypeName(t) == S.BUILDING_TYPE
    assert Usd.SchemaRegistry.GetSchemaKind(t) == Usd.SchemaKind.ConcreteTyped
    assert Usd.SchemaRegistry.IsConcrete(t)


def test_declares_exactly_its_properties(definition):
    xform = Usd.SchemaRegistry().FindConcretePrimDefinition("Xform")
    own = set(definition.GetPropertyNames()) - set(xform.GetPropertyNames())
    assert own == set(S.SCHEMA_PROPERTIES[S.BUILDING_TYPE]) == set(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_property_type_fallback_and_doc(definition, name):
    type_name, fallback = EXPECTED[name]
    attr = definition.GetAttributeDefinition(name)
    assert attr, name
    assert attr.GetTypeName() == type_name
    assert attr.GetVariability() == Sdf.VariabilityVarying
    assert definition.GetAttributeFallbackValue(name) == pytest.approx(fallback)
    assert definition.GetPropertyDocumentation(name).strip()


def test_inherits_xform_properties_with_their_fallbacks(definition):
    xform = Usd.SchemaRegistry().FindConcretePrimDefinition("Xform")
    for name in xform.GetPropertyNames():
        assert name in definition.GetPropertyNames(), name
        ours, theirs = definition.GetPropertyDefinition(name), xform.GetPropertyDefinition(name)
        assert ours.GetVariability() == theirs.GetVariability(), name
        assert ours.IsAttribute() == theirs.IsAttribute(), name
        if theirs.IsAttribute():
            assert (
                definition.GetAttributeDefinition(name).GetTypeName()
                == xform.GetAttributeDefinition(name).GetTypeName()
            ), name
            assert definition.GetAttributeFallbackValue(name) == xform.GetAttributeFallbackValue(name), name
    assert definition.GetAttributeFallbackValue("visibility") == UsdGeom.Tokens.inherited
    assert definition.GetAttributeFallbackValue("purpose") == UsdGeom.Tokens.default_


def test_prim_is_an_xform_and_transforms(prim):
    assert prim.IsA(UsdGeom.Xformable)
    assert prim.IsA(UsdGeom.Imageable)
    assert prim.IsA(UsdGeom.Xform)
    assert prim.IsA(Tf.Type.FindByName(S.BUILDING_TFTYPE))
    assert prim.GetPrimTypeInfo().GetSchemaTypeName() == S.BUILDING_TYPE
    UsdGeom.Xformable(prim).AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    m = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
    assert m.ExtractTranslation() == Gf.Vec3d(1, 2, 3)


def test_fallbacks_on_prim_and_authored_values_round_trip(prim):
    assert prim.GetAttribute(S.ATTR_SCALE).Get() == pytest.approx(1.0)
    assert not prim.GetAttribute(S.ATTR_SCALE).HasAuthoredValue()
    prim.GetAttribute(S.ATTR_PROMPT).Set("a red brick house")
    prim.GetAttribute(S.ATTR_SEED).Set(7)
    prim.GetAttribute(S.ATTR_STOREYS).Set(3)
    text = prim.GetStage().GetRootLayer().ExportToString()
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.ImportFromString(text)
    back_stage = Usd.Stage.Open(layer)
    back = back_stage.GetPrimAtPath("/Building")
    assert back.GetTypeName() == S.BUILDING_TYPE
    assert back.GetAttribute(S.ATTR_PROMPT).Get() == "a red brick house"
    assert back.GetAttribute(S.ATTR_SEED).Get() == 7
    assert back.GetAttribute(S.ATTR_STOREYS).Get() == 3
    assert not back.GetAttribute(S.ATTR_SEED).IsCustom()
    # The schema attribute is not written as a custom attribute.
    assert "custom int bb:seed" not in text and "int bb:seed = 7" in text
