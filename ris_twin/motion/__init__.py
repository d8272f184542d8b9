"""ris_twin.motion."""
