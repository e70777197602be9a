"""Numerics below every layer: eigen-decompositions with finite derivatives."""
