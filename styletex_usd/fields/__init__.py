"""Texture representations behind one interface (see ``base.TextureField``)."""
