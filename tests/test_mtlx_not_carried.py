"""What a MaterialX look shows and what of it a new UsdPreviewSurface cannot carry, read off node
graphs built in memory (the ``mtlx_graph.Node`` protocol both places a network lives give):

- a transmissive surface (standard_surface ``transmission`` > 0, open_pbr ``transmission_weight``
  > 0) shows its ``transmission_color``, a value or an image, not its unused base colour;
- every lobe UsdPreviewSurface has no input for is named where the surface uses it, with the maps
  feeding it, and nothing is named for a surface that uses none.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from styletex_usd.scene.mtlx_carry import carried_inputs, not_in_preview
from styletex_usd.scene.mtlx_graph import surface_look


@dataclass
class FakeNode:
    category: str
    path: str
    values: dict = field(default_factory=dict)
    inputs: dict = field(default_factory=dict)  # name -> FakeNode
    files: dict = field(default_factory=dict)  # name -> (authored, resolved, colour space)

    def value(self, name):
        return None if name in self.inputs else self.values.get(name)

    def upstream(self, name):
        return self.inputs.get(name)

    def file(self, name):
        return self.files.get(name)


def image(name: str, file: str) -> FakeNode:
    return FakeNode("image", f"/M/{name}", files={"file": (file, f"/abs/{file}", "srgb_texture")})


def test_a_glass_shows_its_transmission_colour_not_its_base_colour():
    glass = FakeNode(
        "standard_surface", "/M/Glass", {"base_color": (0.8, 0.1, 0.1), "transmission": 1.0,
                                          "transmission_color": (0.2, 0.5, 0.9)},
    )  # fmt: skip
    look = surface_look(glass)
    assert look.shows == "transmission_color"
    assert look.color == (0.2, 0.5, 0.9) and look.scale == (1.0, 1.0, 1.0) and look.authored

    opaque = FakeNode("standard_surface", "/M/Paint", {"base_color": (0.8, 0.1, 0.1), "transmission": 0.0})
    assert surface_look(opaque).shows == "base_color" and surface_look(opaque).color == (0.8, 0.1, 0.1)


def test_an_open_pbr_glass_shows_the_image_its_transmission_colour_reads():
    tint = image("Tint", "tint.png")
    glass = FakeNode(
        "open_pbr_surface", "/M/Glass", {"transmission_weight": 1.0, "base_color": (0.9, 0.9, 0.9)},
        inputs={"transmission_color": tint},
    )  # fmt: skip
    look = surface_look(glass)
    assert look.shows == "transmission_color"
    assert look.texture is not None and look.texture.asset == "tint.png"


def test_the_lobes_usd_preview_surface_lacks_are_named_with_their_maps():
    scatter, base = image("Scatter", "king_scatter.jpg"), image("Base", "king_base.jpg")
    king = FakeNode(
        "standard_surface", "/M/King", {"subsurface_scale": 0.003, "sheen": 0.5, "coat_color": (1.0, 0.5, 0.5)},
        inputs={"subsurface": scatter, "subsurface_color": base, "base_color": base},
    )  # fmt: skip
    phrases = not_in_preview(king)
    assert phrases == [
        "subsurface: from @king_scatter.jpg@ (subsurface_color from @king_base.jpg@): "
        "UsdPreviewSurface has no subsurface scattering",
        "sheen: 0.5: UsdPreviewSurface has no sheen",
    ]  # coat_color is not named: the surface has no coat
    _, skipped = carried_inputs(king)
    assert phrases[0] in skipped and phrases[1] in skipped

    coated = FakeNode("standard_surface", "/M/Car", {"coat": 1.0, "coat_color": (1.0, 0.5, 0.5)})
    assert not_in_preview(coated) == ["coat_color: (1, 0.5, 0.5): UsdPreviewSurface's clearcoat is untinted"]


def test_a_glass_says_its_transmission_is_not_carried():
    glass = FakeNode("open_pbr_surface", "/M/Glass", {"transmission_weight": 0.8, "fuzz_weight": 0.0})
    assert not_in_preview(glass) == [
        "transmission_weight: 0.8: UsdPreviewSurface has no transmission: the new surface is opaque"
    ]


def test_a_plain_surface_leaves_nothing_behind():
    plain = FakeNode(
        "standard_surface", "/M/Plain", {"base_color": (0.5, 0.5, 0.5), "specular": 1.0,
                                          "specular_color": (1.0, 1.0, 1.0), "transmission": 0.0},
    )  # fmt: skip
    assert not_in_preview(plain) == []
    assert carried_inputs(plain)[1] == []


def test_a_preview_surface_node_carries_its_specular_workflow():
    node = FakeNode("UsdPreviewSurface", "/M/Spec", {"useSpecularWorkflow": 1, "specularColor": (0.2, 0.3, 0.4)})
    carried, skipped = carried_inputs(node)
    values = {c.name: c.value for c in carried}
    assert values["useSpecularWorkflow"] == 1 and values["specularColor"] == (0.2, 0.3, 0.4)
    assert skipped == []


def test_a_preview_surface_that_cannot_be_edited_names_what_its_new_surface_leaves():
    """A UsdPreviewSurface whose network reaches outside its material gets a new surface, which keeps
    none of its other inputs: inspect and the writer say so alike."""
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade

    from styletex_usd.results import ObjectResult
    from styletex_usd.scene.material_edit import carried_summary
    from styletex_usd.scene.write_layer import not_carried

    stage = Usd.Stage.CreateInMemory()
    texture = UsdShade.Shader.Define(stage, "/Shared/Tex")
    texture.CreateIdAttr("UsdUVTexture")
    material = UsdShade.Material.Define(stage, "/Looks/M")
    surface = UsdShade.Shader.Define(stage, "/Looks/M/Surface")
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        texture.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    surface.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.3)
    surface.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.1, 0.1, 0.1))
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    mesh = UsdGeom.Mesh.Define(stage, "/Mesh")
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)

    summary = carried_summary(stage, mesh.GetPrim())
    why = "its network connects to </Shared/Tex.outputs:rgb>, outside the material"
    assert summary["how"] == "new" and summary["why"] == why
    assert summary["not_carried"] == [f"emissiveColor: not carried, {why}", f"roughness: not carried, {why}"]
    result = ObjectResult(prim="/Mesh", name="Mesh", key="k", status="ok")
    assert not_carried(stage, [result]) == {"/Mesh": summary["not_carried"]}
