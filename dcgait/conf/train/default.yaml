# dcgait.training.train: full-batch Adam on the labelled correspondences.
optimizer: adam        # adam | sgd (Nesterov momentum) | newton, lbfgs (to the optimum; set dtype: float64)
lr: 0.005            # 0.02 overshoots in the first epochs on the shipped library and never settles
momentum: 0.9          # sgd only
batch_size: 0          # rows per minibatch, 0 = all; rows stay grouped by context
epochs: 1000           # at most; training stops earlier once converged
# L2 penalty (l2/2)||W||^2 on the *mean* objective; h2sl's lambda on its summed objective
# is l2 * N (N = 27,216 rows for the paper's library: 1e-4 <-> 2.7).
l2: 1.0e-4
# the penalty of the weights on context features other than the behavior's; null: l2.
# Above l2 it shrinks the model toward the library's level frequencies (train.py held_out).
context_l2: null
true_class_weight: 1.0 # weight of the 1-in-21 true rows relative to false rows
tol: 1.0e-4            # adam, sgd: converged when the epoch loss changes by less than tol ...
patience: 3            # ... this many epochs in a row
grad_tol: 1.0e-6       # newton, lbfgs: converged when the gradient's norm is below this
dtype: float32         # float32 | float64
log_every: 10          # epochs between TensorBoard scalars (and accuracy evaluations)
histogram_every: 25    # epochs between weight histograms
