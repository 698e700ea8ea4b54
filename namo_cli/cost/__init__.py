"""Removal-cost estimation (paper III-C, IV-A.3, appendix C).

* :mod:`.dataset`: one real removal in pybullet per sample -> a row of ``dataset.parquet``;
* :mod:`.masks`: the three 40 x 40 masks centred on the robot (the network's input);
* :mod:`.net`: appendix C's CNN;
* :mod:`.training`: training, the 80/20 split by seed, cross-validation, ``d_abs``/``d_avg``;
* :mod:`.estimator`: the :class:`~.estimator.CostEstimator` interface the decision calls.

Nothing is imported here, so ``import namo_cli.cost.masks`` does not pull in torch.
"""
