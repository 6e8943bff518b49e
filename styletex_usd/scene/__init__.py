"""USD side: read a stage into MeshData, and write the output layer (materials, bindings, UVs)."""
