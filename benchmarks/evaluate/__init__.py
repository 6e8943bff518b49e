"""A weights-free quality benchmark: how well textured objects carry a style image's structure.

Not installed with ``styletex_usd`` and imported by nothing of it; it sits on top of it
(``benchmarks/bench_quality.py`` drives it, ``docs/quality.md`` describes it; the benches and the
tests import it from the repository root):

- ``procedural_styles``: held-out style images (strokes, tiles, hatching, dots, dry brush, woodcut)
  and the bundled ones;
- ``methods``: the textures each compared method gives every object (a stylize run, the style
  pasted through the UVs, a world-space triplanar projection), in stylize's folder layout;
- ``views``: held-out cameras, albedo-only renders of the baked textures;
- ``measures``: numbers where lower is better (patch distance, orientation, gradients, palette,
  seams, ghosting, repetition);
- ``pictures``: labelled grids of views, a row per method; ``imageops``: resizing, CIELAB in float32;
- ``looks``: whether each object keeps its own look (rank of lightness, the tones inside an object);
- ``features``, ``colours``: whether an asset stays itself (its features at their own scale, its hues,
  its colours apart, its cut-outs' silhouettes), on the test assets of ``asset_scenes`` (a painted
  head, block-game cubes, cut-out cards, a MaterialX prop).

The test scenes, one builder each, all authored through ``authoring`` (meshes, boxes, cylinders,
preview materials): ``textured_scene`` (props with patterned old looks), ``asset_scenes``,
``props_scene`` (many props of mixed sizes: the worker tests, the scene and speed benches),
``material_scene`` (materials with many maps, a cut-out, MaterialX); ``stand_ins``: result records
of a run that did not run, for timing or testing the layer writer and the previews alone.
"""
