# The paper's visual update (math.md §6.2 option A): recursive-LOST landmarks used as known
# landmarks in a per-frame update with S inflated by H_f P_f H_fᵀ. Kept for comparison.
estimator:
  visual:
    mode: paper
