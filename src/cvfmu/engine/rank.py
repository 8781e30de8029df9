"""The rank decision: when a constraint direction counts as lost.

Shared by the violation measure (:meth:`.model.Mechanism.violation`) and the imposition
(:class:`.methods.MassMetric`), so both leave the same directions free.

W = G M^-1 G^T is factored directly while its reciprocal condition (estimated from its
Cholesky pivots) stays above WELL_CONDITIONED = RANK_CUTOFF^2; past that the SVD of
B = L^-1 G^T (cond(B)^2 = cond(W)) decides the rank, and directions whose singular value is
below RANK_CUTOFF times the largest count as lost. Near a bifurcation (the parallelogram's
flat position) this leaves the vanishing constraint direction free instead of enforcing it
with a multiplier that grows like 1/sigma and picks a branch at random; it is enforced again
as soon as it is well defined.
"""
RANK_CUTOFF = 1e-4
WELL_CONDITIONED = RANK_CUTOFF ** 2
