"""The Delta robot for viewers: the ``delta_markers`` node (robot description and markers for RViz / Foxglove)."""
