"""The shared training loop: a run's setup from a config and a context set, episodes, RM
stepping and shaping, counterfactual experience (CRM), evaluation, seeds over host devices,
chunks, checkpoints and logs. The algorithms it drives live in :mod:`rmgeco.algorithms`."""
