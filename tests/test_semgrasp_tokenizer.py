"""The grasp tokenizer (a hierarchical VQ-VAE): parameters to and from poses, nearest codes passed
straight through, tokens that decode to what the encoder reconstructs, and learning on a toy
hand whose skin is a fixed linear map of the pose (so the test needs no hand model)."""

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from harness.errors import ConfigError
from harness.hands.model import rotation_from_6d, rotation_to_6d
from harness.semgrasp.tokenizer import (
    POSE_DIM,
    GraspTokenizer,
    TokenizerConfig,
    VectorQuantiser,
    grasp_parameters,
    pose_from_parameters,
)
from harness.objects import load_object
from harness.semgrasp.training import GraspSamples, TrainingSettings, reconstruction_error, samples_of, train_tokenizer

SMALL = dict(codebook_sizes=(32, 32, 32), code_dim=16, hidden=64, object_features=32)


def rotations(n, seed=0):
    return torch.as_tensor(Rotation.random(n, random_state=seed).as_matrix(), dtype=torch.float64)


def test_rotations_and_parameters_round_trip():
    R = rotations(8)
    assert torch.allclose(rotation_from_6d(rotation_to_6d(R)), R, atol=1e-12)
    t, dofs = torch.randn(8, 3, dtype=torch.float64), torch.randn(8, 22, dtype=torch.float64)
    centre, size = torch.randn(8, 3, dtype=torch.float64), torch.rand(8, dtype=torch.float64) + 0.05
    x = grasp_parameters(R, t, dofs, centre, size)
    assert x.shape == (8, POSE_DIM + 22)
    R2, t2, dofs2 = pose_from_parameters(x, centre, size)
    assert torch.allclose(R2, R, atol=1e-12) and torch.allclose(t2, t, atol=1e-12) and torch.equal(dofs2, dofs)


def test_nearest_codes_pass_straight_through():
    q = VectorQuantiser(4, 2, commitment=0.25).eval()
    with torch.no_grad():
        q.codebook.weight.copy_(torch.tensor([[1.0, 0.0], [0.0, 2.0], [-1.0, 0.0], [0.0, -1.0]]))
    z = torch.tensor([[3.0, 0.3], [0.2, 0.9], [-0.5, -0.6]], requires_grad=True)
    out = q(z)
    assert out.indices.tolist() == [0, 1, 3]  # the most similar direction; codes are unit vectors
    assert torch.allclose(out.codes, torch.tensor([[1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]))
    out.codes.sum().backward()
    unit = torch.nn.functional.normalize(z.detach(), dim=-1)
    d2 = (unit - out.codes.detach()).square().sum(-1)
    assert out.loss.item() == pytest.approx(1.25 * d2.mean().item(), rel=1e-6)
    # the gradient reaches the encoder through the normalisation, as if there were no codebook
    z2 = z.detach().clone().requires_grad_(True)
    torch.nn.functional.normalize(z2, dim=-1).sum().backward()
    assert torch.allclose(z.grad, z2.grad)
    assert q(torch.tensor([[2.0, 0.0], [0.0, -3.0]])).loss.item() == pytest.approx(0.0, abs=1e-12)


def test_a_codebook_is_seeded_from_the_encoder_and_unused_codes_move():
    torch.manual_seed(0)
    q = VectorQuantiser(8, 3, commitment=0.25, dead_use=0.5, decay=0.5)
    z = torch.nn.functional.normalize(torch.randn(16, 3), dim=-1)
    q(z)  # training: the first batch seeds the codebook with its own rows
    assert all(any(torch.allclose(c, row) for row in z) for c in q.codes(torch.arange(8)))
    for _ in range(4):
        q(z[:1])  # only one code is used: the others fall below the use threshold and move
    assert bool((q.use >= 0.5).all())


def test_configuration_is_checked():
    for bad in (dict(levels=4), dict(codebook_sizes=(8, 1, 8)), dict(code_dim=0), dict(commitment=-1.0)):
        with pytest.raises(ConfigError):
            TokenizerConfig(**bad)


def toy_data(n=384, seed=0):
    """Grasps of six orientations × four manners (with noise) on four box-shaped objects, and a
    linear skin: (samples, pose → vertices)."""
    g = torch.Generator().manual_seed(seed)
    base_R = rotations(6, seed)
    manners = torch.randn(4, 22, generator=g) * 0.5
    R = base_R[torch.randint(0, 6, (n,), generator=g)].float()
    R = rotation_from_6d(rotation_to_6d(R) + 0.05 * torch.randn(n, 6, generator=g))
    dofs = manners[torch.randint(0, 4, (n,), generator=g)] + 0.05 * torch.randn(n, 22, generator=g)
    extents = torch.tensor([[0.06, 0.06, 0.12], [0.2, 0.05, 0.15], [0.03, 0.03, 0.2], [0.08, 0.08, 0.08]])
    obj = torch.randint(0, 4, (n,), generator=g)
    points = (torch.rand(4, 256, 3, generator=g) - 0.5) * extents[:, None]
    size = torch.linalg.norm(extents, dim=-1) / 2
    centre = torch.zeros(n, 3)
    # the palm faces the object from outside it (the hand frame's z leaves the palm)
    t = -(0.8 + 0.05 * torch.randn(n, 1, generator=g)) * size[obj, None] * R[:, :, 2]
    x = grasp_parameters(R, t, dofs, centre, size[obj])
    rest = torch.randn(60, 3, generator=g) * 0.03
    weights = torch.randn(22, 60, 3, generator=g) * 0.005

    def skin(rotation, origin, q):
        local = rest + torch.einsum("bj,jvx->bvx", q, weights)
        return local @ rotation.transpose(1, 2) + origin[:, None]

    samples = GraspSamples(x, obj, points / size[:, None, None], torch.zeros(4, 3), size, ("a", "b", "c", "d"))
    return samples, skin


def train(levels, steps=400, seed=0):
    samples, skin = toy_data()
    model, _ = train_tokenizer(samples, skin, TokenizerConfig(levels=levels, **SMALL), TrainingSettings(steps, seed=seed))
    return model, samples, skin


@pytest.fixture(scope="module")
def trained():
    """A tokenizer of each depth trained on the toy data (one torch thread: the batches are small
    and more threads only contend on a shared machine)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield {levels: train(levels) for levels in (1, 2, 3)}
    finally:
        torch.set_num_threads(threads)


@pytest.mark.parametrize("levels", [1, 2, 3])
def test_tokens_decode_to_the_reconstruction_and_training_lowers_the_error(trained, levels):
    torch.manual_seed(1)
    samples, skin = toy_data()
    before, _ = reconstruction_error(GraspTokenizer(TokenizerConfig(levels=levels, **SMALL)).eval(), samples, skin)
    model, samples, skin = trained[levels]
    after, tokens = reconstruction_error(model, samples, skin)
    assert tokens.shape == (len(samples), levels) and tokens.dtype == torch.int64
    for i in range(levels):
        assert 0 <= tokens[:, i].min() and tokens[:, i].max() < SMALL["codebook_sizes"][i]
        # not collapsed: at least the six orientations in ⟨o⟩, the four manners in ⟨m⟩
        assert len(torch.unique(tokens[:, i])) >= (6, 4, 2)[i]
    with torch.no_grad():
        features = samples.features(model)
        assert torch.allclose(model.decode(tokens, features), model(samples.params, features).reconstruction, atol=1e-5)
    assert after < 0.5 * before


def test_more_tokens_reconstruct_better_on_the_toy_hand(trained):
    errors = {levels: reconstruction_error(*run)[0] for levels, run in trained.items()}
    assert errors[3] < errors[1] and errors[2] < errors[1], errors


def test_same_seed_same_tokenizer():
    a, samples, skin = train(3, steps=20)
    b, *_ = train(3, steps=20)
    assert torch.equal(reconstruction_error(a, samples, skin)[1], reconstruction_error(b, samples, skin)[1])
    assert all(torch.equal(p, q) for p, q in zip(a.state_dict().values(), b.state_dict().values()))


def test_samples_of_catalogue_objects_are_relative_to_each_object():
    R = rotations(3, seed=2).numpy()
    grasps = []
    for i, name in enumerate(("mug", "tomato_soup_can", "mug")):
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = R[i], [0.05 * i, -0.02, 0.1]
        grasps.append((name, pose, np.full(22, 0.1 * i)))
    samples = samples_of(grasps, points=500, seed=0)
    assert samples.names == ("mug", "tomato_soup_can") and samples.objects.tolist() == [0, 1, 0]
    assert samples.points.shape == (2, 500, 3)
    for k, name in enumerate(samples.names):
        obj = load_object(name)
        lower, upper = obj.vertices.min(axis=0), obj.vertices.max(axis=0)
        assert np.allclose(samples.centres[k], (lower + upper) / 2, atol=1e-6)
        assert samples.sizes[k].item() == pytest.approx(np.linalg.norm(upper - lower) / 2, rel=1e-6)
        # surface points inside the unit ball, reaching out to the box's faces
        radius = torch.linalg.norm(samples.points[k], dim=-1)
        assert radius.max() <= 1.0 + 1e-6 and radius.max() > 0.5
    rotation, origin, joints = samples.poses(torch.arange(3))
    assert torch.allclose(rotation, torch.as_tensor(R, dtype=torch.float32), atol=1e-5)
    assert torch.allclose(origin[2], torch.tensor([0.1, -0.02, 0.1]), atol=1e-6)
    assert torch.allclose(joints[:, 0], torch.tensor([0.0, 0.1, 0.2]))
    with pytest.raises(ConfigError, match="no grasps"):
        samples_of([])
