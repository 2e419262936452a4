"""Many runs of one scene: campaign files, the resumable local or Dask runner, and the report."""
