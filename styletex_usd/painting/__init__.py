"""Painting a texture directly from the style image: 2-D synthesis that copies the style's patches
(quilting), charts, seams."""
