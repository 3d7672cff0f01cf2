# Ray actors, one simulator each. address: null starts a local Ray instance; "auto" joins the
# cluster this machine belongs to; "ray://head:10001" joins a remote one.
kind: ray
workers: null          # null: every CPU Ray reports
chunk_size: 4
address: null
