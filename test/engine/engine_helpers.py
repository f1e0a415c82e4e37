"""Helpers shared by the engine tests (imported by name; pytest puts this folder on sys.path)."""
from perspectivenet_core.data.omni3d_json import write_dataset
from perspectivenet_core.data.synth import SynthConfig, generate_scene

#: The tiny model's native input size (short side 128, long side <= 171): no resize in the network.
TINY_SIZE = (171, 128)


def synth_set(out_dir, seeds, size=TINY_SIZE, **synth_options):
    """Real SynthRooms scenes (one per seed) written as an Omni3D JSON set; image ids 0..n-1."""
    records = [generate_scene(seed, SynthConfig(size=size, **synth_options)) for seed in seeds]
    for i, rec in enumerate(records):
        rec.image_id = i
    return write_dataset(out_dir, records)
