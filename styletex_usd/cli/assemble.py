"""Placeholder until the `assemble` command lands."""


def register(app) -> None:  # noqa: ANN001
    pass
