"""File formats, one module per format, each a symmetric ``write_x``/``read_x`` pair."""
