"""ris_twin.io."""
