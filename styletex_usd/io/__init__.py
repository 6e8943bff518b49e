"""File input and output: images (OpenImageIO), atomic writes, caches."""
