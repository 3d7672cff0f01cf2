# Everything in the calling process.
kind: serial
chunk_size: 4
