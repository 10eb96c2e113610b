# GitHub Actions: check every gearbox model on each push and pull request and
# publish the JUnit reports (one testcase per check and load case).  Copy
# this folder's layout into a model repository: models/*.yaml, this workflow
# under .github/workflows/, check_models.sh at the top.
name: design checks
on: [push, pull_request]
jobs:
  check:
    runs-on: ubuntu-latest
    container: debian:12
    steps:
      - uses: actions/checkout@v4
      - name: install dtsim
        # build dtsim from its sources (README: Build); or use a prebuilt image with dtsim in PATH
        run: |
          apt-get update -qq
          apt-get install -y -qq git build-essential cmake pkg-config libsundials-dev libsuitesparse-dev \
            libyaml-dev libudunits2-dev libcjson-dev libcmocka-dev liblapacke-dev libcminpack-dev libgsl-dev \
            libplplot-dev plplot-driver-cairo
          git clone --depth 1 "$DTSIM_REPO" /tmp/dtsim
          cmake -S /tmp/dtsim -B /tmp/dtsim/build -DCMAKE_BUILD_TYPE=Release
          cmake --build /tmp/dtsim/build -j 2 --target dtsim
          cp /tmp/dtsim/build/dtsim /usr/local/bin/
        env:
          DTSIM_REPO: ${{ vars.DTSIM_REPO }}
      - name: dtsim check
        run: bash check_models.sh dtsim models reports
      - name: publish the JUnit report
        if: always()
        uses: mikepenz/action-junit-report@v4
        with:
          report_paths: reports/*.xml
          require_tests: true
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: dtsim-check-reports
          path: reports/
