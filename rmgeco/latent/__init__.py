"""Pictures of what an agent has learnt (the paper's stated next step): the GNN's node
embeddings of every context's reward machine and the Q-network's penultimate layer over the
states greedy episodes visit, projected to two dimensions (:mod:`rmgeco.latent.projection`).

``rmgeco latent RUN`` (:mod:`rmgeco.commands.latent_cmd`) writes the pictures and the
projected points; :func:`rmgeco.latent.points.latent_points` computes the points.
"""
