"""proxexp: proximity-sensing in-hand manipulation experiments (sim and real hand)."""

__version__ = "0.1.0"
