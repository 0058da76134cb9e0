"""Procedural captioned 3D shape corpus that trains the shipped prior."""

from .corpus import Shape, build_corpus, is_held_out, load_or_build, make_shape, normalise
from .families import FAMILIES, FAMILY_PROMPTS

__all__ = ["FAMILIES", "FAMILY_PROMPTS", "Shape", "build_corpus", "is_held_out", "load_or_build",
           "make_shape", "normalise"]
