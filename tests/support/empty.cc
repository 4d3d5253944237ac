// Keeps deeptam_test_support non-empty.
