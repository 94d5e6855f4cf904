"""BBProceduralAPI: a single-apply API schema recording how geometry was built (PCG)."""

import pytest
from pxr import Sdf, Tf, Usd

import bb_usd  # noqa: F401  (registers the schema plugin before any USD use)
from bb_usd.usd import schemas as S

EXPECTED = {
    S.ATTR_PCG_ASSET: (Sdf.ValueTypeNames.String, ""),
    S.ATTR_PCG_INPUTS_HASH: (Sdf.ValueTypeNames.String, ""),
    S.ATTR_PCG_VERSION: (Sdf.ValueTypeNames.Int, 0),
}


@pytest.fixture
def definition():
    d = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(S.PROCEDURAL_API)
    assert d is not None, "BBProceduralAPI has no prim definition: plugin not registered?"
    return d


@pytest.fixture
def stage():
    # Held by pytest for the test's duration: a prim of a collected stage expires.
    return Usd.Stage.CreateInMemory()


@pytest.fixture
def prim(stage):
    return stage.DefinePrim("/Building/Roof_0000", S.COMPONENT_TYPE)


def test_tftype_is_single_apply():
    t = Tf.Type.FindByName(S.PROCEDURAL_API_TFTYPE)
    assert not t.isUnknown
    assert t.IsA(Tf.Type.FindByName("UsdAPISchemaBase"))
    assert Usd.SchemaRegistry.GetAPISchemaTypeName(t) == S.PROCEDURAL_API
    assert Usd.SchemaRegistry.GetSchemaKind(t) == Usd.SchemaKind.SingleApplyAPI


def test_definition_carries_exactly_its_properties(definition):
    assert set(definition.GetPropertyNames()) == set(S.SCHEMA_PROPERTIES[S.PROCEDURAL_API]) == set(EXPECTED)
    for name, (type_name, fallback) in EXPECTED.items():
        assert definition.GetAttributeDefinition(name).GetTypeName() == type_name, name
        assert definition.GetAttributeFallbackValue(name) == fallback, name
        assert definition.GetPropertyDocumentation(name).strip(), name


def test_properties_appear_only_when_applied(prim):
    assert not prim.GetAttribute(S.ATTR_PCG_VERSION).IsDefined()
    assert prim.ApplyAPI(S.PROCEDURAL_API)
    assert prim.HasAPI(Tf.Type.FindByName(S.PROCEDURAL_API_TFTYPE))
    names = prim.GetPropertyNames()
    for name, (type_name, fallback) in EXPECTED.items():
        assert name in names, name
        attr = prim.GetAttribute(name)
        assert not attr.IsCustom() and attr.GetTypeName() == type_name, name
        assert attr.Get() == fallback and not attr.HasAuthoredValue(), name


def test_applied_values_round_trip(prim):
    prim.ApplyAPI(S.PROCEDURAL_API)
    prim.GetAttribute(S.ATTR_PCG_ASSET).Set("roof/gable")
    prim.GetAttribute(S.ATTR_PCG_INPUTS_HASH).Set("0123abcd")
    prim.GetAttribute(S.ATTR_PCG_VERSION).Set(2)
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.ImportFromString(prim.GetStage().GetRootLayer().ExportToString())
    back_stage = Usd.Stage.Open(layer)
    back = back_stage.GetPrimAtPath(prim.GetPath())
    assert back.HasAPI(S.PROCEDURAL_API)
    assert back.GetAttribute(S.ATTR_PCG_ASSET).Get() == "roof/gable"
    assert back.GetAttribute(S.ATTR_PCG_INPUTS_HASH).Get() == "0123abcd"
    assert back.GetAttribute(S.ATTR_PCG_VERSION).Get() == 2
