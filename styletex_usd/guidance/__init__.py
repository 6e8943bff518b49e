"""Guidance modules: interchangeable peers behind ``base.Guidance``; none of them imports USD."""
