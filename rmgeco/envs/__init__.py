"""Environment packages, one per environment (``taxi``, ``office``), each whole in itself:
world, tasks, context spaces and adapters. They never import one another; what their
Gymnasium adapters share is :mod:`rmgeco.envs.adapter_support`."""
