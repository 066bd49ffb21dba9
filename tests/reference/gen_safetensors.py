"""Writes tests/fixtures/io/torch_written.safetensors with the independent Python
writer (safetensors_py.save), plus the same tensors as a text fixture
(torch_written.txt) that the C++ test compares against. Run from anywhere:
python3 tests/reference/gen_safetensors.py
"""
import os

import torch

from fixture_io import write_fixture
from safetensors_py import save

here = os.path.dirname(os.path.abspath(__file__))
out = os.path.join(here, "..", "fixtures", "io")
torch.manual_seed(4)
tensors = {
    "content_encoder.lstm.weight_ih_l0": torch.randn(12, 5),
    "content_encoder.lstm.bias_hh_l0": torch.randn(12),
    "main_decoder.out.weight": torch.randn(3, 4),
    "stats.std": torch.rand(1, 6, dtype=torch.float64) + 0.5,
    "step": torch.tensor([123456789012, -1], dtype=torch.int64),
}
metadata = {"format": "pt", "note": "caf\u00e9 \u2603 \"q\"\ttab"}
os.makedirs(out, exist_ok=True)
save(os.path.join(out, "torch_written.safetensors"), tensors, metadata)
write_fixture(os.path.join(out, "torch_written.txt"),
              {k: v for k, v in tensors.items() if v.dtype != torch.int64},
              comment="Values of torch_written.safetensors (gen_safetensors.py)")
