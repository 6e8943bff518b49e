"""Farm readiness: plan a scene into balanced tasks, run them (locally, on a farm, or on Ray), and
assemble their results into the same output a single-machine run writes."""

#: The names ``--executor`` takes; ``executors.make_executor`` builds them.
EXECUTORS = ("local", "ray")
