"""The paper's experiment and others."""
