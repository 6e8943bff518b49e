"""styletex-usd: scene-level batch texturing of USD stages with the StyleTex method."""

__version__ = "0.1.0"
