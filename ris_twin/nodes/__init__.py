"""ris_twin.nodes: the rclpy nodes (table_source, twin, recorder) and the live runner.

Thin adapters over ris_twin.io, ris_twin.twin and ris_twin.model; see docs/nodes.md. The node
modules import rclpy, so this package imports none of them eagerly.
"""
__all__ = ["live", "recorder", "table_source", "twin"]
