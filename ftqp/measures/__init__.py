"""The paper's fault-susceptibility measures: compiled kernels, jointwise measures, weights, global maxima."""
