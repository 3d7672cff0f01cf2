# A local process pool, one PyBullet client per worker.
kind: pool
workers: null          # null: the CPU count
chunk_size: 4          # rollouts per task (small for load balance)
recycle_after: 200     # tasks per worker before it is replaced (PyBullet memory growth)
max_retries: 3         # resubmissions of a batch after a worker died
