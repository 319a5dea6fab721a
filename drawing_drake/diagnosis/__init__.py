"""The sim-to-real gap diagnosis (DESIGN.md's "The diagnosis")."""
