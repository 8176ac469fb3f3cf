# Cross-module integration tests (CLI end to end, bad input), benchmarks and fuzz targets.
