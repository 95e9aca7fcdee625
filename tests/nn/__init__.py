"""Tests of rmgeco.nn."""
