"""Regenerate sample_data/ (a synthetic, noise-free ankle specimen with its ground truth)."""

from pathlib import Path

from ankle_kin.simulate import write_ankle_specimen

if __name__ == "__main__":
    out = Path(__file__).resolve().parents[1] / "sample_data"
    write_ankle_specimen(out, seed=0, noise_mm=0.0)
    print(f"wrote {out}")
