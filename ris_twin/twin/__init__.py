"""ris_twin.twin."""
