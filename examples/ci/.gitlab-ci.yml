# GitLab CI: check every gearbox model and publish the JUnit reports (the
# merge request's test report shows one testcase per check and load case,
# the failure message with value, limit and margin).
dtsim-check:
  image: debian:12
  before_script:
    - apt-get update -qq
    - >
      apt-get install -y -qq git build-essential cmake pkg-config libsundials-dev libsuitesparse-dev
      libyaml-dev libudunits2-dev libcjson-dev libcmocka-dev liblapacke-dev libcminpack-dev libgsl-dev
      libplplot-dev plplot-driver-cairo
    # build dtsim from its sources (README: Build), or use an image with dtsim in PATH
    - git clone --depth 1 "$DTSIM_REPO" /tmp/dtsim
    - cmake -S /tmp/dtsim -B /tmp/dtsim/build -DCMAKE_BUILD_TYPE=Release
    - cmake --build /tmp/dtsim/build -j 2 --target dtsim
    - cp /tmp/dtsim/build/dtsim /usr/local/bin/
  script:
    - bash check_models.sh dtsim models reports
  artifacts:
    when: always
    paths:
      - reports/
    reports:
      junit: reports/*.xml
