"""Learning the tool: force map, wear, and the iterations that use them."""
