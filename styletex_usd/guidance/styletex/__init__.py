"""The StyleTex guidance: SD1.5 + IP-Adapter style injection (ODCR feature, 13 layers) + depth/normal
ControlNets + Interval Score Matching.

Modules: ``spec`` (model ids from the preset), ``models`` (locate and load, safetensors only),
``ip_adapter`` (style-token injection), ``odcr`` (content removal, cached), ``random_init`` (tiny and
full-size random components), ``control`` / ``ism`` / ``guidance`` (the update and the Guidance).
Nothing heavy is imported here, so the CLI can import the package cheaply.
"""
