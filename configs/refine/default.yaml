# Refinement (dual-Hamiltonian spectral alignment): every field of mmpartial.align.RefineConfig with its
# default. A copy for reference and a starting point for --config / --refine-config; the defaults live in
# the dataclass (mmpartial/align_settings.py), nothing reads this file, tests/test_settings.py keeps it equal.
# Evidence for each choice: docs/refinement.md.
mode: dual            # dual (k LBO + k SI) | lbo (2k) | si (2k)
k: 20                 # eigenvalues per metric in dual mode
c: 10.0               # potential height factor: v = c * mu_k * (tanh(x) + 1), per metric
n_work: 1500          # vertices of the decimated full shape the optimisation runs on (null = full res)
partial_work: density # decimate the partial to the working density before computing its targets
eig_tol: 1.0e-6       # ARPACK tolerance
optimizer: lbfgs      # lbfgs | trust-krylov | trust-ncg | adam
max_iter: 150
max_seconds: 60.0
gtol: 1.0e-7
stall_window: 10      # stop when the best cost falls < stall_rtol over 10 iterations: all 120 CUTS shapes, no loss (reports/refinement/stopping.json)
stall_rtol: 1.0e-3
adam_lr: 0.1
x_in: -2.0            # initial x inside an initial mask
x_out: 1.0            # initial x outside
start_x_in: -3.0      # inside value of the multi-start potentials
threshold: 0.65       # region = u < threshold, u = (tanh(x) + 1) / 2; tuned on folds 1, 2 (min-improvement objective, reports/refinement)
min_component: 0.6    # drop mask components / fill holes smaller than this fraction of the largest (1.0: keep the largest only); tuned
rings: 0              # ring grow (> 0) / shrink (< 0) after cleanup
area_weight: 1.0      # weight of the area term (region area vs partial area); 0 = paper's cost
search: proposals     # axiomatic search: proposals (binary regions ranked by cost, the cheapest refined; experiments/proposals.py) | balls (the paper's multi-start)
proposal_dims: [2, 3, 5, 8]   # proposals: spectral half-spaces in the first m eigenfunctions' embedding
proposal_directions: 40       # proposals: random directions per embedding
proposal_balls: 40            # proposals: geodesic balls at farthest-point centres
proposal_refined: 8           # proposals, select cost: the cheapest refined; the lowest final cost kept
proposal_select: fit-refined  # proposals: fit-refined (best rigid fit of the shortlist, refined; session 15) | fit | cost (session 10)
proposal_shortlist: 10        # proposals, select fit / fit-refined: the cheapest the rigid fit chooses among
n_centres: 10         # multi-start: farthest-point centres
widths: [0.6, 1.2]    # multi-start: bump areas as multiples of the partial's area
screen_iter: 5        # multi-start: iterations per start before screening
n_keep: 2             # multi-start: starts continued after screening
ms_max_iter: 80       # multi-start: iterations of each continued start
select: shot          # shot | cost: final choice among the continued starts
shot_radius: 0.08     # SHOT support radius / sqrt(full area)
alpha: 0.33
eps: 1.0e-8
n_jobs: 1
safeguard: false      # keep the initial mask when the refined one does not lower the binary-mask cost (measured: docs/end_to_end.md)
band: null            # trust region: only the potential within band * sqrt(partial area) of the initial boundary moves (null: off)
start: mask           # mask | probability: x starts from the binary initial mask or a blend by the network's probability
prior_weight: 0.0     # w * mean_A (u - (1 - p))^2 keeps the potential near the network's probability (0: off)
curvature_smoothing: 0.0  # diffuse K over about sqrt(this) vertex spacings before the SI factor (noisy scans; 0: the paper's K)
k_schedule: null      # spectral continuation: e.g. [5, 10] optimises 5, then 10, then k eigenvalues (null: k only)
