# tests/fuzz: filled by the fuzzing work (issue 15)
