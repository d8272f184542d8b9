"""ris_twin.sensors."""
