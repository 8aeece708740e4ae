# A GitHub Actions job that gates a tracker change on accuracy: it builds the CDKF-Track image,
# mounts a data set, runs the tracker and the gate against the stored baseline, and keeps the
# JUnit XML and JSON reports as artefacts. Copy to .github/workflows/tracking-gate.yml.
#
# The data set is not in the repository (licences): the job expects it on the runner, e.g. in a
# cache or a self-hosted runner's disk, at $DATA_DIR (the committed synthetic sample by default).
name: tracking-gate
on:
  pull_request:
  push:
    branches: [main]
# Publishing the JUnit results as a check needs `checks: write`: the default token is read-only
# (always on pull requests from forks, where the publish step then only annotates the log).
permissions:
  contents: read
  checks: write
jobs:
  gate:
    runs-on: ubuntu-latest
    env:
      DATA_DIR: data/sample
      BASELINE: docker/ci-example/baseline.json
    steps:
      - uses: actions/checkout@v4
      - name: Build the image, track, evaluate and gate
        run: docker/ci-example/ci.sh "$DATA_DIR" "$BASELINE" ci-reports
      - name: Keep the reports
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: tracking-gate-reports
          path: ci-reports/
      - name: Publish the gate as test results
        if: always()
        uses: mikepenz/action-junit-report@v4
        with:
          report_paths: ci-reports/junit.xml
