project('tdek', 'fortran', 'c',
  version : '0.6.5',
  meson_version : '>=1.1.0',
  # b_lto: link-time optimisation lets gfortran inline across modules (the kernel's
  # polynomials into density, hydro and gravity); outputs bit-identical, 5-10 % faster
  # (docs/decisions/build-flags.md)
  default_options : ['buildtype=release', 'optimization=3', 'warning_level=1', 'b_lto=true'])

# Fortran engine: one static library used by the executable and the f2py extension.
# Keep one file per line: parallel branches then merge without conflicts.
# the code version and the git description of the source, for --version and the file headers
version_in = configure_file(input : 'fortran/base/version.f90.in', output : 'version.f90.in',
  configuration : {'TDEK_VERSION' : meson.project_version()})
version_source = vcs_tag(input : version_in, output : 'version.f90',
  command : ['git', '-C', meson.current_source_dir(), 'describe', '--always', '--dirty'],
  fallback : 'unknown', replace_string : 'VCS_TAG_PLACEHOLDER')

engine_sources = files(
  'fortran/base/kinds.f90',
  'fortran/base/units.f90',
  'fortran/base/file_utils.f90',
  'fortran/base/sorting.f90',
  'fortran/base/particle_fields.f90',
  'fortran/base/particles.f90',
  'fortran/base/timing.f90',
  'fortran/base/signals.f90',
  'fortran/base/posix.c',
  'fortran/base/options.f90',
  'fortran/base/memory.f90',
  'fortran/spacetime/kerr_geometry.f90',
  'fortran/spacetime/metric_terms.f90',
  'fortran/spacetime/spacetime_kerr_ks.f90',
  'fortran/spacetime/spacetime_kerr_bl.f90',
  'fortran/spacetime/relativistic_acceleration.f90',
  'fortran/spacetime/accel_kerr_ks.f90',
  'fortran/spacetime/accel_kerr_bl.f90',
  'fortran/spacetime/kerr_transforms.f90',
  'fortran/spacetime/spacetime_interface.f90',
  'fortran/spacetime/newtonian_point_mass.f90',
  'fortran/spacetime/kerr_spacetime.f90',
  'fortran/spacetime/kerr_bl.f90',
  'fortran/spacetime/kerr_ks.f90',
  'fortran/spacetime/spacetime.f90',
  'fortran/orbits/orbits.f90',
  'fortran/orbits/orbit_options.f90',
  'fortran/sph/kernel.f90',
  'fortran/sph/tree.f90',
  'fortran/sph/density.f90',
  'fortran/sph/eos.f90',
  'fortran/sph/hydro.f90',
  'fortran/sph/hydro_options.f90',
  'fortran/gravity/gravity.f90',
  'fortran/gravity/gravity_options.f90',
  'fortran/stars/lane_emden.f90',
  'fortran/stars/star_options.f90',
  'fortran/evolve/timestep.f90',
  'fortran/evolve/integrator.f90',
  'fortran/evolve/accretion.f90',
  'fortran/evolve/energy_freeze.f90',
  'fortran/evolve/sph_evolve.f90',
  'fortran/evolve/relax_shift.f90',
  'fortran/io/params.f90',
  'fortran/io/io_hdf5.f90',
  'fortran/io/snapshot.f90',
  'fortran/io/evolution_log.f90',
  'fortran/io/checkpoint.f90',
  'fortran/io/run_directory.f90',
  'fortran/io/run_options.f90',
  'fortran/scenes/run_loop.f90',
  'fortran/scenes/scene_geodesic.f90',
  'fortran/scenes/scene_sph.f90',
)

# Thin binding layer for f2py (iso_c_binding kinds, explicit-shape arrays only).
binding_sources = files(
  'fortran/bindings/bind_base.f90',
  'fortran/bindings/bind_spacetime.f90',
  'fortran/bindings/bind_orbits.f90',
  'fortran/bindings/bind_sph.f90',
  'fortran/bindings/bind_stars.f90',
  'fortran/bindings/bind_accretion.f90',
)

omp = dependency('openmp', language : 'fortran')
hdf5 = dependency('hdf5', language : 'fortran')
fortran_args = ['-fimplicit-none', '-ffree-line-length-none', '-fno-semantic-interposition']
if get_option('debug_checks')
  fortran_args += ['-O0', '-g', '-fcheck=all', '-fbacktrace', '-ffpe-trap=invalid,zero,overflow',
                   '-finit-real=snan']
endif
if get_option('native')
  fortran_args += ['-march=native']
endif

# the engine calls no procedure without an explicit interface (f2py's wrappers do, so
# the extension keeps the plain flags)
engine_args = fortran_args + ['-Werror=implicit-interface']

engine = static_library('tdekengine', [engine_sources, version_source],
  fortran_args : engine_args,
  dependencies : [omp, hdf5],
  pic : true)

py = import('python').find_installation(pure : false)

# the engine goes inside the package (pytdek/tdek), where pytdek.engine finds it; the
# `tdek` on PATH is the console command pytdek.cli (pyproject.toml)
executable('tdek', 'fortran/app/tdek.f90',
  fortran_args : engine_args,
  link_with : engine,
  dependencies : [omp, hdf5],
  install : true,
  install_dir : py.get_install_dir() / 'pytdek')

# f2py extension pytdek._tdek (numpy's documented meson pattern)
py_dep = py.dependency()
# meson refuses absolute include paths inside the source tree (the launcher's .venv is
# there), so a path below the source directory is given relative to it.
include_path_script = '''
import os, sys, numpy, numpy.f2py
src = os.path.realpath(sys.argv[1])
for path in (numpy.get_include(), numpy.f2py.get_include()):
    path = os.path.realpath(path)
    print(os.path.relpath(path, src) if path.startswith(src + os.sep) else path)
'''
include_paths = run_command(py, ['-c', include_path_script, meson.current_source_dir()],
                            check : true).stdout().strip().split('\n')
incdir_numpy = include_paths[0]
incdir_f2py = include_paths[1]
inc_np = include_directories(incdir_numpy, incdir_f2py)

tdek_f2py_source = custom_target('_tdekmodule.c',
  input : binding_sources,
  output : ['_tdekmodule.c', '_tdek-f2pywrappers2.f90'],
  command : [py, '-m', 'numpy.f2py', '@INPUT@', '-m', '_tdek', '--lower', '--build-dir', '@OUTDIR@'])

py.extension_module('_tdek',
  [tdek_f2py_source, binding_sources, incdir_f2py / 'fortranobject.c'],
  fortran_args : fortran_args,
  include_directories : inc_np,
  link_with : engine,
  dependencies : [omp, hdf5, py_dep],
  install : true,
  subdir : 'pytdek')

py.install_sources(
  'pytdek/__init__.py',
  'pytdek/__main__.py',
  'pytdek/engine.py',
  'pytdek/pipeline.py',
  'pytdek/testparticles.py',
  'pytdek/kerr.py',
  'pytdek/orbits.py',
  'pytdek/geodesic_ref.py',
  'pytdek/sph.py',
  'pytdek/gravity.py',
  'pytdek/star.py',
  'pytdek/star_cache.py',
  'pytdek/snapshot.py',
  'pytdek/testproblems.py',
  'pytdek/analysis.py',
  'pytdek/constants.py',
  'pytdek/kerr_periods.py',
  'pytdek/fallback.py',
  'pytdek/boundness.py',
  'pytdek/trajectories.py',
  'pytdek/plots.py',
  'pytdek/analysis_cli.py',
  'pytdek/validation.py',
  'pytdek/options.py',
  'pytdek/docs.py',
  'pytdek/cli.py',
  'pytdek/convert.py',
  'pytdek/progress.py',
  subdir : 'pytdek')
py.install_sources(
  'pytdek/survey/__init__.py',
  'pytdek/survey/spec.py',
  'pytdek/survey/index.py',
  'pytdek/survey/execute.py',
  'pytdek/survey/report.py',
  'pytdek/survey/cli.py',
  subdir : 'pytdek/survey')
