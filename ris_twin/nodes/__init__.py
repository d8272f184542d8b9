"""ris_twin.nodes."""
