# nmd::layers: Linear, LSTM and GRU modules (added with the kernels).
