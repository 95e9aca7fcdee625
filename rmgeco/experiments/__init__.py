"""Transfer experiments: protocol, metrics, results store, presets."""
