!> scene_sph: the SPH scenes.
!!   relax  the star of &star alone (no black hole) from &star ic_file (a placed star in
!!          the star's units G = M* = R* = 1) at fixed entropy; &relax method 'shift':
!!          moved at rest by its accelerations (relax_shift.f90) until the rms shift per
!!          iteration is below &relax shift_stop; 'damped': evolved, damped by &relax
!!          damping per dynamical time, until E_kin/|E_grav| < &relax ekin_stop; either
!!          stops at t_end at the latest and writes output_dir/relaxed_star.h5 (centre of
!!          mass at rest at the origin).
!!   tde    a relaxed star (&star ic_file, any units in its header) scaled to G = c = M_bh = 1,
!!          placed with its centre of mass on the orbit of orbits.f90 (App. A2 of Tejeda et
!!          al. 2017) at r0 and evolved with eq. (3.16) (BL, KS) or Newtonian gravity;
!!          namelist times count from the pericentre passage of that orbit; with
!!          &run stop_when_frozen it stops once the debris' energy distribution has
!!          frozen (energy_freeze.f90).
!!   gas    isolated gas from &particles ic_file in its own code units (G = 1): test
!!          problems such as Sedov (self_gravity = .false.) and Evrard.
module scene_sph
   use kinds, only: dp, i8
   use units, only: unit_system_t, stellar_units, time_unit_seconds, rsun_cgs
   use params, only: params_t, msg_len
   use particles, only: particles_t, particles_allocate_sph, particles_sort_by_id
   use spacetime, only: spacetime_t, spacetime_create
   use integrator, only: kdk4_step
   use orbits, only: orbit_initial_state, orbit_error_text, tidal_radius, orbit_ok
   use accretion, only: accretion_radius
   use snapshot, only: snapshot_header_t, snapshot_write, snapshot_read, snapshot_read_units, snapshot_has, &
                       particles_check
   use sph_evolve, only: sph_config_t, sph_initialise, sph_advance_interval, sph_ok, split_steps
   use relax_shift, only: shift_state_t, relax_shift_interval, relax_shift_measure
   use tree, only: tree_t
   use energy_freeze, only: freeze_state_t, freeze_measure_t, freeze_verdict_t, freeze_setup, specific_energy, &
                            freeze_measure, freeze_check, freeze_pack, freeze_unpack
   use run_loop, only: scene_t, run_failed
   use timing
   implicit none
   private

   real(dp), parameter :: deg = 3.141592653589793238_dp/180.0_dp
   !> relax: no early stop before this many dynamical times
   real(dp), parameter :: relax_min_time = 3.0_dp
   !> pericentre search: orbital step factor of the fourth-order integrator
   real(dp), parameter :: pericentre_eta = 0.001_dp
   !> outputs within this fraction of dt_output of pericentre count as at pericentre
   real(dp), parameter :: freeze_time_slack = 1.0e-9_dp

   !> the SPH scenes' state beyond the particles: the evolution's configuration and tree
   type, extends(scene_t), public :: sph_scene_t
      type(sph_config_t) :: cfg
      type(tree_t) :: tree
      logical :: relax = .false.          !< scene relax: stop early once E_kin/|E_grav| < ekin_stop
      real(dp) :: ekin_stop = 0.0_dp
      type(freeze_state_t) :: freeze     !< scene tde: the freeze test (run.stop_when_frozen)
      real(dp) :: dt_output = 0.0_dp      !< code units
      character(len=8) :: t_unit_name = ''
      logical :: shift = .false.          !< scene relax, method shift (relax_shift.f90)
      real(dp) :: shift_stop = 0.0_dp
      type(shift_state_t) :: shift_state
   contains
      procedure :: prepare => sph_prepare
      procedure :: advance => sph_advance
      procedure :: start => sph_start
      procedure :: stop_requested => sph_stop_requested
      procedure :: memory_pack => sph_memory_pack
      procedure :: memory_unpack => sph_memory_unpack
      procedure :: finish => sph_finish
   end type sph_scene_t

contains

   !> read and set up the particles of the scene; nothing is written. ierr = 2: bad input
   subroutine sph_prepare(self, p, parts, ierr, msg)
      class(sph_scene_t), intent(inout) :: self
      type(params_t), intent(in) :: p
      type(particles_t), intent(out) :: parts
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      character(len=:), allocatable :: path, key
      type(unit_system_t) :: file_units, star_units
      logical :: has_units
      character(len=16) :: file_scene
      real(dp) :: time

      ierr = 0
      if (p%run%scene == 'gas') then
         path = trim(p%particles%ic_file)
         key = 'particles.ic_file'
      else
         path = trim(p%star%ic_file)
         key = 'star.ic_file'
         if (len(path) == 0) then
            ierr = 2
            msg = 'star.ic_file: empty; scene '//trim(p%run%scene)//' reads its star from a file '// &
                  '(./tdek builds a placed or relaxed star and passes it on)'
            return
         end if
      end if
      call snapshot_read(path, parts, time, ierr, msg)
      if (ierr == 0 .and. parts%n == 0) then
         ierr = 2
         msg = 'holds no particles'
      end if
      if (ierr == 0 .and. .not. snapshot_has(path, 'InternalEnergy')) then
         ierr = 2
         msg = 'PartType0/InternalEnergy missing (gas needs its specific internal energy)'
      end if
      if (ierr == 0 .and. p%run%scene == 'gas' .and. .not. snapshot_has(path, 'Velocities')) then
         ierr = 2
         msg = 'PartType0/Velocities missing'
      end if
      if (ierr == 0) call particles_check(parts, .true., ierr, msg)
      if (ierr /= 0) then
         ierr = 2
         msg = key//' = '''//path//''': '//trim(msg)
         return
      end if
      if (p%run%scene == 'tde' .and. parts%n /= p%star%n_particles) &
         write (*, '(a,i0,a,i0,a)') 'tdek: star.ic_file holds ', parts%n, ' particles; star.n_particles = ', &
            p%star%n_particles, ' is not used (the file decides)'
      call snapshot_read_units(path, file_units, has_units, file_scene)

      self%cfg%gamma = p%star%gamma
      self%cfg%timestep = p%timestep
      self%cfg%gravity = p%gravity
      self%cfg%integrator = p%integrator
      self%cfg%hydro = p%hydro
      self%header%scene = p%run%scene
      self%header%gamma = p%star%gamma
      star_units = stellar_units(p%star%mass_msun, p%star%radius_rsun)

      select case (trim(p%run%scene))
      case ('gas')
         self%header%coords = 'none'
         if (has_units) then
            self%header%units = file_units
         else
            self%header%units = star_units
         end if
         self%t_unit_code = 1.0_dp
      case ('relax')
         self%header%coords = 'none'
         ! the star's own units; a file in other units is converted
         if (has_units) call convert_units(parts, file_units, star_units)
         self%header%units = star_units
         self%cfg%damping = p%relax%damping    ! per dynamical time, which is 1 here
         self%relax = .true.
         self%ekin_stop = p%relax%ekin_stop
         self%shift = p%relax%method == 'shift'
         self%shift_stop = p%relax%shift_stop
         if (self%shift) self%cfg%damping = p%relax%shift_damping
         self%cfg%isentropic_k = polytropic_constant(parts, p%star%gamma)
         self%t_unit_code = time_unit_seconds(p%run%t_unit, p%units)/star_units%time_s
      case ('tde')
         ! a relaxed star (Scene 'relax') is in its own units, G = M* = R* = 1, whatever M* and R*
         ! it was relaxed with: a polytrope is homologous, so it becomes the star of &star (the
         ! star cache keeps one star per N and gamma, relaxed as M* = 1 Msun, R* = 1 Rsun)
         if (has_units .and. file_scene == 'relax' .and. .not. same_star(file_units, star_units)) &
            write (*, '(a,es10.3,a,es10.3,a)') 'tdek: star.ic_file is a relaxed star in its own units: scaled to '// &
            'M* = ', p%star%mass_msun, ' Msun, R* = ', p%star%radius_rsun, ' Rsun (&star)'
         if (.not. has_units .or. file_scene == 'relax') file_units = star_units
         call convert_units(parts, file_units, p%units)
         self%header%units = p%units
         call spacetime_create(p%blackhole%coords, p%blackhole%spin, self%st, ierr)
         self%header%coords = self%st%name()
         self%header%spin = p%blackhole%spin
         self%header%bh_mass_msun = p%blackhole%mass_msun
         self%header%has_pericentre = .true.
         self%has_bh = .true.
         self%r_acc = accretion_radius(self%st, p%accretion%accretion_margin)
         self%cfg%has_bh = .true.
         self%cfg%st = self%st
         self%cfg%relativistic = self%st%relativistic()
         self%cfg%r_acc = self%r_acc
         self%t_unit_code = p%t_unit_code
         call place_on_orbit(p, parts, self, ierr, msg)
         if (ierr /= 0) return
         call setup_freeze_test(p, self, ierr, msg)
         if (ierr /= 0) return
      end select
      ! after the set-up, which reads the file's densities (polytropic_constant): the SPH
      ! fields replace them (particle_fields.f90 sph_derived), those the scene needs
      call particles_allocate_sph(parts, split_steps(self%cfg), self%cfg%relativistic)
   end subroutine sph_prepare

   !> the two unit systems are one star's (mass and length equal to 1e-12)
   pure logical function same_star(a, b)
      type(unit_system_t), intent(in) :: a, b
      real(dp), parameter :: tol = 1.0e-12_dp
      same_star = abs(a%mass_g/b%mass_g - 1.0_dp) < tol .and. abs(a%length_cm/b%length_cm - 1.0_dp) < tol
   end function same_star

   !> rescale mass, length, velocity, energy and h from units a to units b (G = 1 in both)
   subroutine convert_units(parts, a, b)
      type(particles_t), intent(inout) :: parts
      type(unit_system_t), intent(in) :: a, b
      real(dp) :: fm, fl, fv
      integer :: n
      n = parts%n
      fm = a%mass_g/b%mass_g
      fl = a%length_cm/b%length_cm
      fv = a%velocity_cm_s/b%velocity_cm_s
      parts%mass(1:n) = parts%mass(1:n)*fm
      parts%pos(:, 1:n) = parts%pos(:, 1:n)*fl
      parts%h(1:n) = parts%h(1:n)*fl
      parts%vel(:, 1:n) = parts%vel(:, 1:n)*fv
      parts%u(1:n) = parts%u(1:n)*fv**2
      parts%pot(1:n) = parts%pot(1:n)*fv**2
      parts%rho(1:n) = parts%rho(1:n)*fm/fl**3
   end subroutine convert_units

   !> scene tde: the freeze test's scales, E_ref = G M R*/r_t^2 (R* from the header's star
   !! radius, as pytdek.boundness.energy_reference) and the specific energy of the orbit
   subroutine setup_freeze_test(p, scene, ierr, msg)
      type(params_t), intent(in) :: p
      class(sph_scene_t), intent(inout) :: scene
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      real(dp) :: r_t, r_star, eps_orbit
      msg = ''
      call tidal_radius(p%blackhole%mass_msun, p%star%mass_msun, p%star%radius_rsun, r_t, ierr)
      if (ierr == 0) call specific_energy(scene%st, scene%header%orbit_pos, scene%header%orbit_vel, eps_orbit, ierr)
      if (ierr /= 0) then
         ierr = 2
         msg = 'run.stop_when_frozen: no tidal radius or orbital energy for these &star, &orbit values'
         return
      end if
      r_star = scene%header%star_radius_rsun*rsun_cgs/scene%header%units%length_cm
      scene%dt_output = p%run%dt_output*scene%t_unit_code
      scene%t_unit_name = p%run%t_unit
      call freeze_setup(scene%freeze, p%freeze, p%freeze%freeze_interval*scene%t_unit_code, r_star/r_t**2, &
                        eps_orbit)
   end subroutine setup_freeze_test

   !> the star's centre of mass onto the orbit; every particle gets the orbit's velocity;
   !! the time to pericentre from the fourth-order integrator along that geodesic
   subroutine place_on_orbit(p, parts, scene, ierr, msg)
      type(params_t), intent(in) :: p
      type(particles_t), intent(inout) :: parts
      class(sph_scene_t), intent(inout) :: scene
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      real(dp) :: r_t, r_p, x(3), v(3), cm(3), mtot, t_peri
      integer :: k, n
      n = parts%n
      call tidal_radius(p%blackhole%mass_msun, p%star%mass_msun, p%star%radius_rsun, r_t, ierr)
      r_p = r_t/p%orbit%beta
      call orbit_initial_state(scene%st, r_p, p%orbit%eccentricity, p%orbit%theta_a_deg*deg, p%orbit%r0_rt*r_t, &
                               p%orbit%theta0_deg*deg, x, v, ierr)
      if (ierr /= orbit_ok) then
         msg = 'orbit: no initial state for these &orbit and &blackhole values: '//trim(orbit_error_text(ierr))
         ierr = 2
         return
      end if
      if (r_p < scene%cfg%r_acc) then
         ierr = 2
         write (msg, '(a,es10.3,a,es10.3,a)') 'orbit.beta: pericentre r_p = ', r_p, ' M lies inside the accretion radius ', &
            scene%cfg%r_acc, ' M'
         return
      end if
      mtot = sum(parts%mass(1:n))
      cm = matmul(parts%pos(:, 1:n), parts%mass(1:n))/mtot
      do k = 1, n
         parts%pos(:, k) = parts%pos(:, k) - cm + x
         parts%vel(:, k) = v
      end do
      call time_to_pericentre(scene%st, x, v, t_peri, ierr)
      if (ierr /= 0) then
         ierr = 2
         msg = 'orbit: the centre-of-mass orbit does not reach a pericentre (plunge?)'
         return
      end if
      scene%t_offset = t_peri
      scene%header%has_orbit = .true.
      scene%header%orbit_pos = x
      scene%header%orbit_vel = v
      scene%header%pericentre_time = t_peri
      scene%header%star_mass_msun = p%star%mass_msun
      scene%header%star_radius_rsun = p%star%radius_rsun
      scene%header%beta = p%orbit%beta
      write (*, '("tdek: star placed at r0 = ",es11.4," M (r_t = ",es11.4," M, r_p = ",es11.4, &
               &" M); pericentre at t = ",es11.4," M")') norm2(x), r_t, r_p, t_peri
   end subroutine place_on_orbit

   !> coordinate time of the first minimum of r along the geodesic from (x, v): adaptive
   !! fourth-order steps until dr/dt changes sign, then bisection on the length of one
   !! step from the last state before the change
   subroutine time_to_pericentre(st, x0, v0, t_peri, ierr)
      class(spacetime_t), intent(in) :: st
      real(dp), intent(in) :: x0(3), v0(3)
      real(dp), intent(out) :: t_peri
      integer, intent(out) :: ierr
      real(dp), parameter :: zero_force(0:3) = 0.0_dp
      integer, parameter :: max_steps = 10000000, bisections = 60
      real(dp) :: x(3), v(3), a(3), lorentz, t, dt, xs(3), vs(3), as(3), ls, lo, hi, mid
      integer :: step, n_eval, k
      logical :: ok
      x = x0; v = v0; t = 0.0_dp
      call st%acceleration(x, v, zero_force, a, lorentz)
      n_eval = 0
      ierr = 1
      if (st%radial_velocity(x, v) >= 0.0_dp) return
      do step = 1, max_steps
         dt = pericentre_eta*sqrt(st%radius(x)**3)
         xs = x; vs = v; as = a; ls = lorentz
         call kdk4_step(st, xs, vs, as, ls, zero_force, dt, 1.0e-14_dp, ok, n_eval)
         if (.not. ok) return
         if (st%radial_velocity(xs, vs) >= 0.0_dp) then
            lo = 0.0_dp
            hi = dt
            do k = 1, bisections
               mid = 0.5_dp*(lo + hi)
               xs = x; vs = v; as = a; ls = lorentz
               call kdk4_step(st, xs, vs, as, ls, zero_force, mid, 1.0e-14_dp, ok, n_eval)
               if (st%radial_velocity(xs, vs) < 0.0_dp) then
                  lo = mid
               else
                  hi = mid
               end if
            end do
            t_peri = t + 0.5_dp*(lo + hi)
            ierr = 0
            return
         end if
         x = xs; v = vs; a = as; lorentz = ls
         t = t + dt
         if (st%radius(x) < st%horizon()) return
      end do
   end subroutine time_to_pericentre

   !> one synchronisation interval of the SPH evolution
   subroutine sph_advance(self, parts, dt_sync, timer, elapsed, ierr, msg)
      class(sph_scene_t), intent(inout) :: self
      type(particles_t), intent(inout) :: parts
      real(dp), intent(in) :: dt_sync
      type(timing_t), intent(inout) :: timer
      real(dp), intent(out) :: elapsed
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      if (self%shift) then
         call relax_shift_interval(self%cfg, parts, self%tree, timer, dt_sync, self%shift_stop, self%shift_state, &
                                   elapsed, ierr, msg)
         if (ierr /= 0) ierr = run_failed
         return
      end if
      call sph_advance_interval(self%cfg, parts, self%tree, timer, dt_sync, self%departed, ierr, msg, elapsed)
      if (ierr /= sph_ok) ierr = run_failed
   end subroutine sph_advance

   !> forces and levels of a fresh run
   subroutine sph_start(self, parts, dt_first, timer, ierr, msg)
      class(sph_scene_t), intent(inout) :: self
      type(particles_t), intent(inout) :: parts
      real(dp), intent(in) :: dt_first
      type(timing_t), intent(inout) :: timer
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      if (self%shift) then
         ! the forces, densities and entropy-fixed u of the placed star, for output 0
         call relax_shift_measure(self%cfg, parts, self%tree, timer, self%shift_state%rms, &
                                  self%shift_state%dt_global, ierr, msg)
         self%shift_state%measured = ierr == 0
         return
      end if
      call sph_initialise(self%cfg, parts, self%tree, timer, dt_first, ierr, msg)
   end subroutine sph_start

   !> scene relax: relaxed once E_kin/|E_grav| < ekin_stop (after relax_min_time), or
   !! (method shift) once the rms shift is below shift_stop; scene tde with
   !! run.stop_when_frozen: frozen (freeze_test, at outputs only)
   logical function sph_stop_requested(self, parts, time, at_output) result(stop_now)
      class(sph_scene_t), intent(inout) :: self
      type(particles_t), intent(in) :: parts
      real(dp), intent(in) :: time
      logical, intent(in) :: at_output
      real(dp) :: ratio
      stop_now = .false.
      if (self%freeze%enabled .and. at_output) stop_now = freeze_test(self, parts, time - self%t_offset)
      if (self%shift) then
         stop_now = self%shift_state%converged
         if (.not. stop_now) write (*, '("tdek: relaxing: rms shift ",es10.3," h after ",i0," iterations")') &
            self%shift_state%rms, self%shift_state%iterations
         if (stop_now) write (*, '("tdek: relaxed: rms shift ",es10.3," h < ",es10.3," h after ",i0, &
                                  &" iterations (t = ",es11.4,")")') self%shift_state%rms, self%shift_stop, &
            self%shift_state%iterations, time
         return
      end if
      if (.not. self%relax .or. time < relax_min_time) return
      ratio = kinetic_ratio(parts)
      stop_now = ratio < self%ekin_stop
      if (stop_now) write (*, '("tdek: relaxed: E_kin/|E_grav| = ",es10.3," < ",es10.3," at t = ",es11.4)') &
         ratio, self%ekin_stop, time
   end function sph_stop_requested

   !> the freeze test at an output (time: code time since pericentre; only outputs at or
   !! after pericentre are measured); one log line per comparison
   logical function freeze_test(self, parts, time) result(frozen)
      class(sph_scene_t), intent(inout) :: self
      type(particles_t), intent(in) :: parts
      real(dp), intent(in) :: time
      type(freeze_measure_t) :: m
      type(freeze_verdict_t) :: verdict
      integer :: ierr
      real(dp) :: unit
      frozen = .false.
      if (time < -freeze_time_slack*self%dt_output) return
      call freeze_measure(self%freeze, self%st, parts, time, m, ierr)
      if (ierr /= 0) then
         write (*, '(a)') 'tdek: freeze test skipped at this output: a particle has no constants of motion'
         return
      end if
      call freeze_check(self%freeze, m, self%dt_output, verdict)
      if (.not. verdict%compared) return
      frozen = verdict%frozen
      unit = self%t_unit_code
      write (*, '("tdek: freeze test at t = ",es11.4,1x,a,": Delta E/E_ref = ",f8.4,", changed by ",es9.2, &
               &" (relative) and dM/dE by ",es9.2," (mass fraction) since t = ",es11.4,1x,a,"; tolerance ",es9.2)') &
         time/unit, trim(self%t_unit_name), verdict%spread, verdict%spread_change, verdict%histogram_change, &
         verdict%since/unit, trim(self%t_unit_name), self%freeze%tolerance
      if (frozen) write (*, '("tdek: stopping: the debris'' energy distribution is frozen at t = ",es11.4,1x,a, &
                            &" after pericentre (run.stop_when_frozen)")') time/unit, trim(self%t_unit_name)
   end function freeze_test

   !> the freeze test's kept measures for the checkpoint (nothing when it is off)
   subroutine sph_memory_pack(self, packed)
      class(sph_scene_t), intent(inout) :: self
      real(dp), allocatable, intent(out) :: packed(:)
      if (self%freeze%enabled) call freeze_pack(self%freeze, packed)
   end subroutine sph_memory_pack

   !> a restart with the freeze test: its kept measures (none when the checkpoint was
   !! written without the test: it starts afresh)
   subroutine sph_memory_unpack(self, packed, ierr, msg)
      class(sph_scene_t), intent(inout) :: self
      real(dp), allocatable, intent(in) :: packed(:)
      integer, intent(out) :: ierr
      character(len=*), intent(inout) :: msg
      ierr = 0
      if (.not. (self%freeze%enabled .and. allocated(packed))) return
      call freeze_unpack(self%freeze, packed, ierr)
      if (ierr /= 0) msg = 'run.stop_when_frozen: the checkpoint''s record of the freeze test is not readable; '// &
                           'restart with stop_when_frozen = .false. or start a new run'
   end subroutine sph_memory_unpack

   !> scene relax: the relaxed star
   subroutine sph_finish(self, parts, output_dir, ierr)
      class(sph_scene_t), intent(inout) :: self
      type(particles_t), intent(inout) :: parts
      character(len=*), intent(in) :: output_dir
      integer, intent(out) :: ierr
      character(len=msg_len) :: msg
      type(timing_t) :: scratch_timer
      ierr = 0
      if (self%shift .and. .not. self%shift_state%measured) then
         ! stopped at t_end after a shift: density, u and potential at the final positions
         call relax_shift_measure(self%cfg, parts, self%tree, scratch_timer, self%shift_state%rms, &
                                  self%shift_state%dt_global, ierr, msg)
         if (ierr /= 0) return
         self%shift_state%measured = .true.
         call particles_sort_by_id(parts)
      end if
      if (self%relax) call write_relaxed_star(output_dir//'/relaxed_star.h5', self%header, parts, ierr)
   end subroutine sph_finish

   !> K = (gamma - 1) u / rho^(gamma - 1) of the placed star (median over the particles),
   !! from the Lane-Emden u and rho that the set-up wrote. Particles at or beyond the
   !! surface carry u = 0 there and are left out (they used to switch the constraint off:
   !! one such particle made the whole relaxation non-isentropic); 0 (no constraint) when
   !! no particle has u > 0 and rho > 0
   function polytropic_constant(parts, gamma) result(k_poly)
      type(particles_t), intent(in) :: parts
      real(dp), intent(in) :: gamma
      real(dp) :: k_poly
      real(dp), allocatable :: values(:)
      logical, allocatable :: usable(:)
      integer :: n, n_usable
      n = parts%n
      k_poly = 0.0_dp
      allocate (usable, source=(parts%rho(1:n) > 0.0_dp .and. parts%u(1:n) > 0.0_dp))
      n_usable = count(usable)
      if (n_usable == 0) return
      values = pack((gamma - 1.0_dp)*parts%u(1:n)/max(parts%rho(1:n), tiny(1.0_dp))**(gamma - 1.0_dp), usable)
      call sort_real(values)
      k_poly = values((n_usable + 1)/2)
   end function polytropic_constant

   subroutine sort_real(values)
      real(dp), intent(inout) :: values(:)
      real(dp) :: tmp
      integer :: i, j
      ! Shell sort: a few thousand to a million values once per run
      integer :: gap
      gap = size(values)/2
      do while (gap > 0)
         do i = gap + 1, size(values)
            tmp = values(i)
            j = i
            do while (j > gap)
               if (values(j - gap) <= tmp) exit
               values(j) = values(j - gap)
               j = j - gap
            end do
            values(j) = tmp
         end do
         gap = gap/2
      end do
   end subroutine sort_real

   !> E_kin / |E_grav| about the centre of mass
   function kinetic_ratio(parts) result(ratio)
      type(particles_t), intent(in) :: parts
      real(dp) :: ratio, cmv(3), e_kin, e_grav
      integer :: k
      cmv = matmul(parts%vel(:, 1:parts%n), parts%mass(1:parts%n))/sum(parts%mass(1:parts%n))
      e_kin = 0.0_dp
      e_grav = 0.0_dp
      do k = 1, parts%n
         e_kin = e_kin + 0.5_dp*parts%mass(k)*sum((parts%vel(:, k) - cmv)**2)
         e_grav = e_grav + 0.5_dp*parts%mass(k)*parts%pot(k)
      end do
      ratio = e_kin/max(abs(e_grav), tiny(1.0_dp))
   end function kinetic_ratio

   !> relaxed_star.h5: centre of mass at rest at the origin, velocities zeroed
   subroutine write_relaxed_star(path, header, parts, ierr)
      character(len=*), intent(in) :: path
      type(snapshot_header_t), intent(in) :: header
      type(particles_t), intent(inout) :: parts
      integer, intent(out) :: ierr
      real(dp) :: cm(3)
      integer :: k
      cm = matmul(parts%pos(:, 1:parts%n), parts%mass(1:parts%n))/sum(parts%mass(1:parts%n))
      do k = 1, parts%n
         parts%pos(:, k) = parts%pos(:, k) - cm
      end do
      parts%vel(:, 1:parts%n) = 0.0_dp
      call snapshot_write(path, header, parts, ierr)
   end subroutine write_relaxed_star

end module scene_sph
