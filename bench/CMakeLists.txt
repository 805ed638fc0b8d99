# placeholder until benchmarks land
