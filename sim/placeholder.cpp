namespace lscan {}
