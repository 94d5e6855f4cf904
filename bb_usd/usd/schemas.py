"""Registration of the codeless bb-usd schema plugin (schemas_usd/), and its names.

Rule: `register_schemas()` runs once, from `import bb_usd`, before any stage or schema-registry
use. The plugin registry cannot be re-run, so a test that needs a different plugin state runs in
a subprocess.

Every schema, attribute and relationship name of the plugin is a constant here: other code never
spells these strings itself. schemas_usd/schema.usda is the source of truth; tests check that the
constants and the registered definitions agree.
"""

from __future__ import annotations

from importlib import resources

from pxr import Plug, Sdf, Tf, Usd

_registered = False

# --- schema type names (the prim typeName / applied-API name; the TfType alias) ---------------
BUILDING_TYPE = "BBBuilding"
COMPONENT_TYPE = "BBComponent"
STYLE_API = "BBStyleAPI"
ATTACHMENT_API = "BBAttachmentAPI"
PROCEDURAL_API = "BBProceduralAPI"

# --- TfType names (plugInfo.json Types keys). Validators' `schemaTypes` need THESE. -----------
BUILDING_TFTYPE = "BBSchemasBuilding"
COMPONENT_TFTYPE = "BBSchemasComponent"
STYLE_API_TFTYPE = "BBSchemasStyleAPI"
ATTACHMENT_API_TFTYPE = "BBSchemasAttachmentAPI"
PROCEDURAL_API_TFTYPE = "BBSchemasProceduralAPI"

TFTYPE_BY_SCHEMA = {
    BUILDING_TYPE: BUILDING_TFTYPE,
    COMPONENT_TYPE: COMPONENT_TFTYPE,
    STYLE_API: STYLE_API_TFTYPE,
    ATTACHMENT_API: ATTACHMENT_API_TFTYPE,
    PROCEDURAL_API: PROCEDURAL_API_TFTYPE,
}
TYPED_SCHEMAS = (BUILDING_TYPE, COMPONENT_TYPE)
API_SCHEMAS = (STYLE_API, ATTACHMENT_API, PROCEDURAL_API)

# --- BBBuilding -----------------------------------------------------------------------------
ATTR_PROMPT = "bb:prompt"  # string
ATTR_SEED = "bb:seed"  # int
ATTR_GENERATOR = "bb:generator"  # string
ATTR_SCALE = "bb:scale"  # float, metres per normalised layout unit
ATTR_STOREYS = "bb:storeys"  # int

# --- BBComponent ----------------------------------------------------------------------------
ATTR_CATEGORY = "bb:category"  # token, one of bb_usd.layout.CATEGORIES
ATTR_SIZE = "bb:size"  # float3, metres, full extent
ATTR_BOX_INDEX = "bb:boxIndex"  # int, fallback -1
ATTR_FLOATING = "bb:floating"  # bool, fallback false


# --- BBStyleAPI -----------------------------------------------------------------------------
ATTR_STYLE_FAMILY = "bb:style:family"
ATTR_STYLE_MATERIAL = "bb:style:material"
ATTR_STYLE_SOURCE = "bb:style:source"  # planner id, or STYLE_SOURCE_USER
ATTR_STYLE_RATIONALE = "bb:style:rationale"
STYLE_SOURCE_USER = "user"

# --- BBAttachmentAPI ------------------------------------------------------------------------
REL_ATTACHMENT_TARGET = "bb:attachment:target"
ATTR_ATTACHMENT_FACE = "bb:attachment:face"  # token, one of ATTACHMENT_FACES
ATTR_ATTACHMENT_UV = "bb:attachment:uv"  # float2
ATTACHMENT_FACES = ("+x", "-x", "+y", "-y", "top", "bottom")

# --- BBProceduralAPI ------------------------------------------------------------------------
ATTR_PCG_ASSET = "bb:pcg:asset"
ATTR_PCG_INPUTS_HASH = "bb:pcg:inputsHash"
ATTR_PCG_VERSION = "bb:pcg:version"

# The properties each schema itself declares (not the inherited Xform ones).
SCHEMA_PROPERTIES = {
    BUILDING_TYPE: (ATTR_PROMPT, ATTR_SEED, ATTR_GENERATOR, ATTR_SCALE, ATTR_STOREYS),
    COMPONENT_TYPE: (ATTR_CATEGORY, ATTR_SIZE, ATTR_BOX_INDEX, ATTR_FLOATING),
    STYLE_API: (ATTR_STYLE_FAMILY, ATTR_STYLE_MATERIAL, ATTR_STYLE_SOURCE, ATTR_STYLE_RATIONALE),
    ATTACHMENT_API: (REL_ATTACHMENT_TARGET, ATTR_ATTACHMENT_FACE, ATTR_ATTACHMENT_UV),
    PROCEDURAL_API: (ATTR_PCG_ASSET, ATTR_PCG_INPUTS_HASH, ATTR_PCG_VERSION),
}

# What a client without our plugin sees instead of our types (declared in schema.usda as
# customData fallbackTypes; the schema registry reads them from generatedSchema.usda).
FALLBACK_PRIM_TYPES = {BUILDING_TYPE: ["Xform"], COMPONENT_TYPE: ["Xform"]}


def plugin_folder() -> str:
    return str(resources.files("bb_usd.schemas_usd"))


def register_schemas() -> None:
    global _registered
    if _registered:
        return
    Plug.Registry().RegisterPlugins(plugin_folder())
    _registered = True
    if not Tf.Type.FindByName(COMPONENT_TFTYPE):
        raise RuntimeError(f"bb-usd schema plugin did not register from {plugin_folder()}")


def author_fallback_prim_types(target: Usd.Stage | Sdf.Layer) -> None:
    """Write the layer metadata `fallbackPrimTypes` (BBBuilding/BBComponent -> [Xform]).

    A stage: written into its root layer, whatever the edit target is. A layer: written into that
    layer (use this for every sublayer that defines our types, e.g. layout.usda, since a client
    may open it on its own). This is `Usd.Stage.WriteFallbackPrimTypes()`, which merges the
    registry's fallbacks into any fallbackPrimTypes already there; it raises where the edit
    target is not the root or session layer, hence the edit context.
    """
    if isinstance(target, Sdf.Layer):
        stage = Usd.Stage.Open(target, Usd.Stage.LoadNone)
    else:
        stage = target
    with Usd.EditContext(stage, stage.GetRootLayer()):
        stage.WriteFallbackPrimTypes()
    written = stage.GetRootLayer().pseudoRoot.GetInfo(Usd.Tokens.fallbackPrimTypes)
    for type_name, fallbacks in FALLBACK_PRIM_TYPES.items():
        if list(written.get(type_name, [])) != fallbacks:
            raise RuntimeError(
                f"fallbackPrimTypes for {type_name} not written (got {dict(written)}); "
                "was the bb-usd plugin registered before the first stage was opened?"
            )
