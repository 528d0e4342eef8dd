"""Reports of torch tensors: a hidden test may report a tensor, even one that requires grad,
and the grader reads its numbers (``rlcourse.reports`` never imports torch itself)."""
import numpy as np
import torch

from rlcourse.reports import decode, encode


def test_a_tensor_that_requires_grad_is_reported_as_its_values():
    weight = torch.tensor([[1.5, -2.0], [0.25, 3.0]], dtype=torch.float64, requires_grad=True)
    key, value = decode(encode("cell:1", weight * 2))
    assert key == "cell:1"
    assert value.dtype == np.float64 and value.tolist() == [[3.0, -4.0], [0.5, 6.0]]


def test_float32_int_and_bool_tensors_keep_their_kind_and_shape():
    _, floats = decode(encode("k", torch.tensor([0.1], dtype=torch.float32)))
    assert floats.dtype == np.float64 and floats.tolist() == [float(np.float32(0.1))]
    _, ints = decode(encode("k", torch.arange(6).reshape(2, 3)))
    assert ints.dtype == np.int64 and ints.shape == (2, 3) and ints.ravel().tolist() == list(range(6))
    _, flags = decode(encode("k", torch.tensor([True, False])))
    assert flags.dtype == bool and flags.tolist() == [True, False]
    _, scalar = decode(encode("k", torch.tensor(2.5, requires_grad=True)))
    assert scalar.shape == () and float(scalar) == 2.5


def test_an_object_whose_detach_fails_is_unreadable_not_an_error():
    class Broken:
        def detach(self):
            raise RuntimeError("no")
        cpu = detach

        def __repr__(self):
            return "Broken()"
    _, value = decode(encode("k", Broken()))
    assert value == "Broken()"


def test_a_list_of_scalar_tensors_without_grad_reads_as_numbers():
    # lists keep numpy's own rules (a list of tensors that require grad stays unreadable)
    _, value = decode(encode("k", [torch.tensor(1.0), torch.tensor(2.0)]))
    assert value.tolist() == [1.0, 2.0]
