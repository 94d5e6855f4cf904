"""BBStyleAPI: a single-apply API schema for a component's chosen style."""

import pytest
from pxr import Sdf, Tf, Usd

import bb_usd  # noqa: F401  (registers the schema plugin before any USD use)
from bb_usd.usd import schemas as S

EXPECTED = {
    S.ATTR_STYLE_FAMILY: (Sdf.ValueTypeNames.String, ""),
    S.ATTR_STYLE_MATERIAL: (Sdf.ValueTypeNames.String, ""),
    S.ATTR_STYLE_SOURCE: (Sdf.ValueTypeNames.String, ""),
    S.ATTR_STYLE_RATIONALE: (Sdf.ValueTypeNames.String, ""),
}


@pytest.fixture
def definition():
    d = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(S.STYLE_API)
    assert d is not None, "BBStyleAPI has no prim definition: plugin not registered?"
    return d


@pytest.fixture
def stage():
    # Held by pytest for the test's duration: a prim of a collected stage expires.
    return Usd.Stage.CreateInMemory()


@pytest.fixture
def prim(stage):
    return stage.DefinePrim("/Building/Wall_0000", S.COMPONENT_TYPE)


def test_tftype_is_single_apply():
    t = Tf.Type.FindByName(S.STYLE_API_TFTYPE)
    assert not t.isUnknown
    assert t.IsA(Tf.Type.FindByName("UsdAPISchemaBase"))
    assert Usd.SchemaRegistry.GetAPISchemaTypeName(t) == S.STYLE_API
    assert Usd.SchemaRegistry.GetSchemaKind(t) == Usd.SchemaKind.SingleApplyAPI
    assert Usd.SchemaRegistry.IsAppliedAPISchema(t)
    assert not Usd.SchemaRegistry.IsMultipleApplyAPISchema(t)


def test_definition_carries_exactly_its_properties(definition):
    assert set(definition.GetPropertyNames()) == set(S.SCHEMA_PROPERTIES[S.STYLE_API]) == set(EXPECTED)
    for name, (type_name, fallback) in EXPECTED.items():
        assert definition.GetAttributeDefinition(name).GetTypeName() == type_name, name
        assert definition.GetAttributeFallbackValue(name) == fallback, name
        assert definition.GetPropertyDocumentation(name).strip(), name


def test_properties_appear_only_when_applied(prim):
    assert not prim.HasAPI(S.STYLE_API)
    assert not prim.GetAttribute(S.ATTR_STYLE_FAMILY).IsDefined()
    assert prim.ApplyAPI(S.STYLE_API)
    assert prim.HasAPI(S.STYLE_API)
    assert prim.HasAPI(Tf.Type.FindByName(S.STYLE_API_TFTYPE))
    assert S.STYLE_API in prim.GetAppliedSchemas()
    names = prim.GetPropertyNames()
    for name, (type_name, fallback) in EXPECTED.items():
        assert name in names, name
        attr = prim.GetAttribute(name)
        assert attr.IsDefined() and not attr.IsCustom(), name
        assert attr.GetTypeName() == type_name, name
        assert attr.Get() == fallback, name
        assert not attr.HasAuthoredValue(), name
    prim.RemoveAPI(S.STYLE_API)
    assert not prim.GetAttribute(S.ATTR_STYLE_FAMILY).IsDefined()


def test_applied_values_round_trip(prim):
    prim.ApplyAPI(S.STYLE_API)
    prim.GetAttribute(S.ATTR_STYLE_FAMILY).Set("victorian")
    prim.GetAttribute(S.ATTR_STYLE_SOURCE).Set(S.STYLE_SOURCE_USER)
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.ImportFromString(prim.GetStage().GetRootLayer().ExportToString())
    back_stage = Usd.Stage.Open(layer)
    back = back_stage.GetPrimAtPath(prim.GetPath())
    assert back.HasAPI(S.STYLE_API)
    assert back.GetAttribute(S.ATTR_STYLE_FAMILY).Get() == "victorian"
    assert back.GetAttribute(S.ATTR_STYLE_SOURCE).Get() == "user"
    assert back.GetAttribute(S.ATTR_STYLE_MATERIAL).Get() == ""
