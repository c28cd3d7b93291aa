"""all-MiniLM-L6-v2 (sentence-transformers, Apache-2.0) as plain files for SPOTS.

:data:`MODEL_DIR` holds ``model.safetensors``, ``tokenizer.json`` and ``config.json``, which
the embedded reasoner of ``spots`` loads; the ``spots`` package finds this folder through
``importlib`` at import.
"""

from pathlib import Path

__version__ = "0.1.0"

#: The folder holding the model files.
MODEL_DIR: Path = Path(__file__).resolve().parent / "all_minilm_l6_v2"
