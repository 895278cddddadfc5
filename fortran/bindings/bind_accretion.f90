!> bind_accretion: f2py entry points to the accretion path of the SPH evolution
!! (sph_evolve.f90, docs/decisions/accretion-path.md) for the tests: the step a particle
!! asks for, the force covector F of eq. (3.16), and one synchronisation interval of gas
!! around a Kerr hole with the event counters of timing.json.
!! coords: 1-based index into spacetime.f90 coords_names (as bind_spacetime).
module bind_accretion
   use iso_c_binding, only: c_double, c_int
   use kinds, only: dp, sp, i8
   use spacetime, only: spacetime_t, spacetime_create_by_index
   use particles, only: particles_t, particles_allocate, particles_allocate_sph, particles_sort_by_id, particles_derive
   use particle_fields, only: f_rho
   use sph_evolve, only: sph_config_t, sph_initialise, sph_advance_interval, wanted_dt, force_covector, plunging_orbit, split_steps
   use accretion, only: accretion_record_t, accretion_radius
   use hydro, only: viscosity_cullen_dehnen
   use tree, only: tree_t
   use timing, only: timing_t
   implicit none
   private
   public :: accretion_wanted_dt, accretion_force_covector, accretion_interval, accretion_plunging

contains

   !> a configuration of the SPH evolution around the hole `coords` with spin a*
   subroutine make_config(coords, spin, eta_orbit, cfg, ierr)
      integer(c_int), intent(in) :: coords
      real(c_double), intent(in) :: spin, eta_orbit
      type(sph_config_t), intent(out) :: cfg
      integer(c_int), intent(out) :: ierr
      integer :: status
      ierr = 1
      call spacetime_create_by_index(int(coords), spin, cfg%st, status)
      if (status /= 0) return
      ierr = 0
      cfg%has_bh = .true.
      cfg%relativistic = cfg%st%relativistic()
      cfg%r_acc = accretion_radius(cfg%st, 0.01_dp)
      cfg%timestep%eta_orbit = eta_orbit
      cfg%hydro%viscosity_switch = viscosity_cullen_dehnen
   end subroutine make_config

   !> the step wanted by a particle at rest at each x(:, j) with no SPH forces (only the
   !! orbital criterion applies: Gamma = 1 there is below the light-cone threshold)
   subroutine accretion_wanted_dt(m, coords, spin, eta_orbit, x, dt, ierr)
      integer(c_int), intent(in) :: m, coords
      real(c_double), intent(in) :: spin, eta_orbit, x(3, m)
      real(c_double), intent(out) :: dt(m)
      integer(c_int), intent(out) :: ierr
      type(sph_config_t) :: cfg
      type(particles_t) :: parts
      integer :: j
      dt = 0.0_c_double
      call make_config(coords, spin, eta_orbit, cfg, ierr)
      if (ierr /= 0) return
      call particles_allocate(parts, m)
      call particles_allocate_sph(parts)
      parts%pos = x
      parts%h = 1.0_dp
      do j = 1, m
         dt(j) = wanted_dt(cfg, parts, j)
      end do
   end subroutine accretion_wanted_dt

   !> whether each state (x, v) is on a plunging orbit (the capture test of sph_evolve.f90)
   subroutine accretion_plunging(m, coords, spin, x, v, plunging, ierr)
      integer(c_int), intent(in) :: m, coords
      real(c_double), intent(in) :: spin, x(3, m), v(3, m)
      integer(c_int), intent(out) :: plunging(m), ierr
      type(sph_config_t) :: cfg
      integer :: j
      plunging = 0
      call make_config(coords, spin, 1.0_c_double, cfg, ierr)
      if (ierr /= 0) return
      do j = 1, m
         plunging(j) = merge(1, 0, plunging_orbit(cfg%st, x(:, j), v(:, j)))
      end do
   end subroutine accretion_plunging

   !> F_lam (lam = 0..3) of each particle from its predicted state and SPH forces;
   !! relativistic = 0 gives the Newtonian form (coords 1 = newtonian)
   subroutine accretion_force_covector(m, coords, spin, gamma, vel, u, lorentz, dudt, divv, &
                                       dlnlorentz_dt, acc_sph, acc_grav, dpot_dt, force, ierr)
      integer(c_int), intent(in) :: m, coords
      real(c_double), intent(in) :: spin, gamma, vel(3, m), u(m), lorentz(m), dudt(m), divv(m)
      real(c_double), intent(in) :: dlnlorentz_dt(m), acc_sph(3, m), acc_grav(3, m), dpot_dt(m)
      real(c_double), intent(out) :: force(0:3, m)
      integer(c_int), intent(out) :: ierr
      type(sph_config_t) :: cfg
      type(particles_t) :: parts
      integer :: j
      force = 0.0_c_double
      call make_config(coords, spin, 1.0_c_double, cfg, ierr)
      if (ierr /= 0) return
      cfg%gamma = gamma
      call particles_allocate(parts, m)
      call particles_allocate_sph(parts)
      parts%vpred = vel
      parts%u = u
      parts%lorentz = lorentz
      parts%dudt = dudt
      parts%divv = real(divv, sp)
      parts%dlnlorentz_dt = dlnlorentz_dt
      parts%acc_sph = acc_sph
      parts%acc_grav = acc_grav
      parts%acc_force = acc_sph + acc_grav   ! the form scenes that are not relativistic store
      parts%dpot_dt = dpot_dt
      do j = 1, m
         call force_covector(cfg, parts, j, force(:, j))
      end do
   end subroutine accretion_force_covector

   !> one interval dt_sync of n gas particles (no self-gravity unless self_gravity /= 0),
   !! from sph_initialise, with the viscosity floor alpha_min (0 with u = 0: no SPH force). On exit the first n_out entries hold the particles left, in ID
   !! order (ids 1..n on entry), departed_ids(1:n_departed) those removed inside the
   !! interval, counters = light-cone failures, unconverged kicks, retries, captures;
   !! ierr: 0, 1 bad spacetime, 3 a failed interval (the state as left)
   subroutine accretion_interval(n, coords, spin, eta_orbit, max_level, self_gravity, hole_substeps, alpha_min, &
                                 dt_sync, pos, vel, mass, u, h, rho, lorentz, acc, n_out, n_departed, &
                                 departed_ids, departed_mass, counters, ierr)
      integer(c_int), intent(in) :: n, coords, max_level, self_gravity, hole_substeps
      real(c_double), intent(in) :: spin, eta_orbit, alpha_min, dt_sync
      real(c_double), intent(inout) :: pos(3, n), vel(3, n), mass(n), u(n), h(n)
      real(c_double), intent(out) :: rho(n), lorentz(n), acc(3, n), departed_mass
      integer(c_int), intent(out) :: n_out, n_departed, ierr
      integer(c_int), intent(out) :: departed_ids(n), counters(4)
      type(sph_config_t) :: cfg
      type(particles_t) :: parts
      type(tree_t) :: t
      type(timing_t) :: timer
      type(accretion_record_t) :: departed
      character(len=256) :: msg
      integer :: status, k
      rho = 0.0_c_double
      lorentz = 0.0_c_double
      acc = 0.0_c_double
      departed_ids = 0
      departed_mass = 0.0_c_double
      counters = 0
      n_out = 0
      n_departed = 0
      call make_config(coords, spin, eta_orbit, cfg, ierr)
      if (ierr /= 0) return
      cfg%timestep%max_level = max_level
      cfg%gravity%self_gravity = self_gravity /= 0
      cfg%integrator%hole_substeps = hole_substeps /= 0
      cfg%hydro%alpha_min = alpha_min
      call particles_allocate(parts, n)
      call particles_allocate_sph(parts, split_steps(cfg), cfg%relativistic)
      parts%pos = pos
      parts%vel = vel
      parts%mass = mass
      parts%u = u
      parts%h = h
      parts%id = [(int(k, i8), k = 1, n)]
      call sph_initialise(cfg, parts, t, timer, dt_sync, status, msg)
      if (status == 0) call sph_advance_interval(cfg, parts, t, timer, dt_sync, departed, status, msg)
      ierr = merge(0, 3, status == 0)
      call particles_sort_by_id(parts)
      n_out = parts%n
      pos(:, 1:n_out) = parts%pos(:, 1:n_out)
      vel(:, 1:n_out) = parts%vel(:, 1:n_out)
      mass(1:n_out) = parts%mass(1:n_out)
      u(1:n_out) = parts%u(1:n_out)
      h(1:n_out) = parts%h(1:n_out)
      call particles_derive(parts, f_rho, rho(1:n_out))
      lorentz(1:n_out) = parts%lorentz(1:n_out)
      acc(:, 1:n_out) = parts%acc(:, 1:n_out)
      n_departed = departed%n
      if (departed%n > 0) then
         departed_ids(1:departed%n) = int(departed%ids(1:departed%n), c_int)
         departed_mass = departed%mass_total
      end if
      counters = int([timer%light_cone_failures, timer%kick_failures, timer%kick_retries, timer%captures], c_int)
   end subroutine accretion_interval

end module bind_accretion
