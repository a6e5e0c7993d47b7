"""Helpers the tests share: paths, harnesses around real processes, fault proxies, fuzzing strategies."""
