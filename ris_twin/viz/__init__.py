"""ris_twin.viz."""
