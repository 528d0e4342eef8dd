"""Chapter 5 exercises: value-function approximation, linear TD, the deadly triad and DQN."""
import numpy as np

from autograder.spec import Assignment, Code, Exercise, Given, Markdown, Test, introduction
from solutions import dqn


def _store_cases():
    buffer = dqn.new_replay_buffer(4, (2,), dtype=np.float64)
    for i in range(7):
        dqn.store_transition(buffer, [i, -i], i % 2, float(i), [i + 1, -i], i == 6)
    return {"rewards": buffer.rewards, "observations": buffer.observations, "position": buffer.position,
            "size": buffer.size, "terminated": buffer.terminated.astype(np.int64)}


ASSIGNMENT = Assignment("ch05_fa", [
    introduction("Chapter 5 exercises: function approximation and DQN", """
        Use only the random generators you are given (`rng`, a numpy Generator; torch networks
        come with their weights). Torch runs on one thread.
    """),
    Code("""
        from dataclasses import dataclass

        import numpy as np
        import torch
        from torch import nn

        import rlcourse  # registers the course environments
        from rlcourse.checks import check_close, check_equal

        torch.set_num_threads(1)
    """, "setup"),
    Given((dqn.ReplayBuffer, dqn.Batch, dqn.new_replay_buffer), "given_buffer"),
    Exercise(dqn.store_transition),
    Test("store_transition_circular", 1, visible="""
        buffer = new_replay_buffer(3, (1,), dtype=np.float64)
        for i in range(4):
            store_transition(buffer, [i], 0, float(i), [i + 1], False)
        check_close(buffer.rewards, [3.0, 1.0, 2.0], "rewards after 4 transitions into 3 slots")
        check_equal([buffer.position, buffer.size], [1, 3], "[position, size]")
    """, hidden="""
        buffer = new_replay_buffer(4, (2,), dtype=np.float64)
        for i in range(7):
            store_transition(buffer, [i, -i], i % 2, float(i), [i + 1, -i], i == 6)
        check_close(buffer.rewards, $rewards, "rewards after 7 transitions into 4 slots")
        check_close(torch.as_tensor(buffer.observations, dtype=torch.float64).requires_grad_(), $observations, "observations after 7 transitions")
        check_equal([buffer.position, buffer.size], [$position, $size], "[position, size] after 7 transitions into 4 slots")
    """, expected=_store_cases),
])
