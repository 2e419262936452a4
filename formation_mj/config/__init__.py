"""Scene and fleet files to frozen, validated objects."""
