"""The exercises of notebook 05-evaluation: each judge computes what is right from the inputs the
notebook passes it (see ``pco.exercises``)."""

from __future__ import annotations

from pco.exercises import exercise
