"""ris_twin.model."""
