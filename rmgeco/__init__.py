"""rmgeco: transfer in deep RL with reward-machine graph embeddings as context."""

__version__ = "0.1.0"
