def test_copies_of_a_result_keep_their_views_on_the_block():
    """A :class:`GeneralJointwise` (and :class:`Jointwise`) copied or pickled keeps g, a, ... as
    views of its own block, which is what the kernels write (``compute(..., out)``)."""
    import copy
    import pickle

    import numpy as np

    from ftqp.measures.general import GeneralJointwise
    from ftqp.measures.jointwise import Jointwise

    for out in (GeneralJointwise.empty(3, 5), Jointwise.empty(3)):
        out.block[:] = np.arange(out.block.size, dtype=float)
        for twin in (copy.deepcopy(out), pickle.loads(pickle.dumps(out))):
            assert type(twin) is type(out) and twin.block is not out.block
            assert np.array_equal(twin.block, out.block)
            twin.block[:] = -1.0
            assert np.all(twin.g == -1.0) and np.all(twin.dswing == -1.0) and out.g[0] == 0.0
