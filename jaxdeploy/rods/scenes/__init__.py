"""The paper's beam scenes and single-rod reference scenes (builders reused by examples, CLI, tests)."""

from jaxdeploy.rods.scenes.elastica import (cantilever_scene, chord_amplitude, pinned_elastica,
                       pinned_elastica_scene, solve_pinned_elastica)

__all__ = ["cantilever_scene", "chord_amplitude", "pinned_elastica", "pinned_elastica_scene", "solve_pinned_elastica"]
