"""ris_twin.study."""
