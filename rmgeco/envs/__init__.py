"""Environment packages beyond Multi-Taxi, one subpackage each."""
