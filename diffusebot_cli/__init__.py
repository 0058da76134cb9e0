"""diffusebot: breed soft robots with a physics-augmented diffusion model (Wang et al., NeurIPS 2023)."""

import os

__version__ = "0.1.0"

# Taichi prints a banner on import and hundreds of benign autodiff warnings while compiling
# gradient kernels; keep the user's terminal for our own output (override by setting these).
os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")
os.environ.setdefault("TI_LOG_LEVEL", "error")
