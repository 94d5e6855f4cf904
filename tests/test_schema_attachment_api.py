"""BBAttachmentAPI: a single-apply API schema attaching a component to a face of another."""

import pytest
from pxr import Gf, Sdf, Tf, Usd

import bb_usd  # noqa: F401  (registers the schema plugin before any USD use)
from bb_usd.usd import schemas as S

FACES = ["+x", "-x", "+y", "-y", "top", "bottom"]


@pytest.fixture
def definition():
    d = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(S.ATTACHMENT_API)
    assert d is not None, "BBAttachmentAPI has no prim definition: plugin not registered?"
    return d


@pytest.fixture
def stage():
    stage = Usd.Stage.CreateInMemory()
    stage.DefinePrim("/Building", S.BUILDING_TYPE)
    stage.DefinePrim("/Building/Wall_0000", S.COMPONENT_TYPE)
    stage.DefinePrim("/Building/Wall_0000/Window_0000", S.COMPONENT_TYPE)
    return stage


def test_tftype_is_single_apply():
    t = Tf.Type.FindByName(S.ATTACHMENT_API_TFTYPE)
    assert not t.isUnknown
    assert t.IsA(Tf.Type.FindByName("UsdAPISchemaBase"))
    assert Usd.SchemaRegistry.GetAPISchemaTypeName(t) == S.ATTACHMENT_API
    assert Usd.SchemaRegistry.GetSchemaKind(t) == Usd.SchemaKind.SingleApplyAPI


def test_definition(definition):
    assert (
        set(definition.GetPropertyNames())
        == set(S.SCHEMA_PROPERTIES[S.ATTACHMENT_API])
        == {S.REL_ATTACHMENT_TARGET, S.ATTR_ATTACHMENT_FACE, S.ATTR_ATTACHMENT_UV}
    )
    assert definition.GetRelationshipDefinition(S.REL_ATTACHMENT_TARGET)
    assert not definition.GetAttributeDefinition(S.REL_ATTACHMENT_TARGET)
    face = definition.GetAttributeDefinition(S.ATTR_ATTACHMENT_FACE)
    assert face.GetTypeName() == Sdf.ValueTypeNames.Token
    assert (
        list(definition.GetPropertyMetadata(S.ATTR_ATTACHMENT_FACE, "allowedTokens"))
        == FACES
        == list(S.ATTACHMENT_FACES)
    )
    uv = definition.GetAttributeDefinition(S.ATTR_ATTACHMENT_UV)
    assert uv.GetTypeName() == Sdf.ValueTypeNames.Float2
    assert definition.GetAttributeFallbackValue(S.ATTR_ATTACHMENT_UV) == Gf.Vec2f(0, 0)
    for name in S.SCHEMA_PROPERTIES[S.ATTACHMENT_API]:
        assert definition.GetPropertyDocumentation(name).strip(), name


def test_properties_appear_only_when_applied(stage):
    window = stage.GetPrimAtPath("/Building/Wall_0000/Window_0000")
    assert not window.GetRelationship(S.REL_ATTACHMENT_TARGET).IsDefined()
    assert window.ApplyAPI(S.ATTACHMENT_API)
    assert window.HasAPI(Tf.Type.FindByName(S.ATTACHMENT_API_TFTYPE))
    names = window.GetPropertyNames()
    for name in S.SCHEMA_PROPERTIES[S.ATTACHMENT_API]:
        assert name in names, name
    rel = window.GetRelationship(S.REL_ATTACHMENT_TARGET)
    assert rel.IsDefined() and not rel.IsCustom()
    assert rel.GetTargets() == []
    face = window.GetAttribute(S.ATTR_ATTACHMENT_FACE)
    assert face.IsDefined() and not face.IsCustom()
    assert list(face.GetMetadata("allowedTokens")) == FACES
    assert window.GetAttribute(S.ATTR_ATTACHMENT_UV).Get() == Gf.Vec2f(0, 0)


def test_attachment_round_trips(stage):
    window = stage.GetPrimAtPath("/Building/Wall_0000/Window_0000")
    window.ApplyAPI(S.ATTACHMENT_API)
    window.GetRelationship(S.REL_ATTACHMENT_TARGET).SetTargets(["/Building/Wall_0000"])
    for face in FACES:  # every allowed token is a legal token value
        assert window.GetAttribute(S.ATTR_ATTACHMENT_FACE).Set(face)
    window.GetAttribute(S.ATTR_ATTACHMENT_FACE).Set("+y")
    window.GetAttribute(S.ATTR_ATTACHMENT_UV).Set(Gf.Vec2f(0.25, 0.5))
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.ImportFromString(stage.GetRootLayer().ExportToString())
    back_stage = Usd.Stage.Open(layer)
    back = back_stage.GetPrimAtPath(window.GetPath())
    assert back.HasAPI(S.ATTACHMENT_API)
    assert back.GetRelationship(S.REL_ATTACHMENT_TARGET).GetTargets() == [Sdf.Path("/Building/Wall_0000")]
    assert back.GetAttribute(S.ATTR_ATTACHMENT_FACE).Get() == "+y"
    assert back.GetAttribute(S.ATTR_ATTACHMENT_UV).Get() == Gf.Vec2f(0.25, 0.5)
