!> params: the run parameters of a namelist file (CONTRACT.md, README "Namelist reference").
!! Every option is declared once, by the module that owns it (base/options.f90 reads,
!! checks and writes them); this module only gathers the owners' option types into one
!! params_t, checks the combinations that span groups and derives the units. Adding a
!! key touches its owner's options type and the code that uses it, nothing here.
!! Library code: errors are returned as (ierr, message), never stopped on.
module params
   use kinds, only: dp
   use units, only: unit_system_t, geometric_units, time_unit_seconds
   use options, only: option_registry_t, options_read_file, options_apply_override, options_check_ranges, &
                      options_write, options_write_doc, options_write_json, options_write_record, &
                      options_compare_record, options_free_keys, option_fail, value_len, message_len, record_len, format_real, &
                      int_text
   use file_utils, only: file_exists
   use orbits, only: tidal_radius, orbit_initial_state, orbit_error_text, orbit_ok
   use units, only: pi
   use memory, only: available_memory_bytes, memory_sph_bytes_per_particle
   use run_options, only: run_options_t, particles_options_t, run_options_register, run_options_validate, &
                          particles_options_register
   use spacetime, only: blackhole_options_t, blackhole_options_register, spacetime_t, spacetime_create
   use star_options, only: star_options_t, relax_options_t, star_options_register, relax_options_register
   use orbit_options, only: orbit_options_t, orbit_options_register, orbit_options_validate
   use timestep, only: timestep_options_t, timestep_options_register
   use integrator, only: integrator_options_t, integrator_options_register, integrator_options_validate
   use gravity_options, only: gravity_options_t, gravity_options_register
   use hydro_options, only: hydro_options_t, hydro_options_register, hydro_options_validate
   use accretion, only: accretion_options_t, accretion_options_register
   use evolution_log, only: evolution_options_t, evolution_options_register
   use energy_freeze, only: freeze_options_t, freeze_options_register, freeze_options_validate
   implicit none
   private

   integer, parameter, public :: path_len = value_len
   integer, parameter, public :: msg_len = message_len
   public :: record_len
   !> automatic orbital timestep factors: the fourth-order geodesic scene reaches 1e-6 of r
   !! over ten radial periods with 0.005; SPH steps are mostly set by Courant and force limits
   real(dp), parameter :: eta_orbit_geodesic = 0.005_dp
   real(dp), parameter :: eta_orbit_sph = 0.02_dp
   !> the most snapshots a run may write (a dt_output that would write more is a mistake)
   real(dp), parameter :: max_outputs = 1.0e5_dp
   real(dp), parameter :: degree = pi/180.0_dp
   real(dp), parameter :: megabyte = 1024.0_dp**2

   !> every option of a run, grouped by owner, and what follows from them
   type, public :: params_t
      type(run_options_t) :: run
      type(freeze_options_t) :: freeze
      type(blackhole_options_t) :: blackhole
      type(star_options_t) :: star
      type(orbit_options_t) :: orbit
      type(relax_options_t) :: relax
      type(particles_options_t) :: particles
      type(timestep_options_t) :: timestep
      type(gravity_options_t) :: gravity
      type(integrator_options_t) :: integrator
      type(evolution_options_t) :: evolution
      type(accretion_options_t) :: accretion
      type(hydro_options_t) :: hydro
      ! derived
      type(unit_system_t) :: units
      real(dp) :: t_unit_code = 1.0_dp   !< one namelist time unit in code units
   end type params_t

   public :: params_read, params_write, params_write_doc, params_write_json, params_record, params_compare, &
             params_restartable_keys

contains

   !> the registry of every option, pointing into p (the order here is the order of
   !! the groups and keys in --check, run_parameters.txt and the README table)
   subroutine params_register(reg, p)
      type(option_registry_t), intent(inout) :: reg
      type(params_t), target, intent(inout) :: p
      call run_options_register(reg, p%run)
      call freeze_options_register(reg, p%freeze)
      call blackhole_options_register(reg, p%blackhole)
      call star_options_register(reg, p%star)
      call orbit_options_register(reg, p%orbit)
      call relax_options_register(reg, p%relax)
      call particles_options_register(reg, p%particles)
      call timestep_options_register(reg, p%timestep)
      call gravity_options_register(reg, p%gravity)
      call integrator_options_register(reg, p%integrator)
      call evolution_options_register(reg, p%evolution)
      call accretion_options_register(reg, p%accretion)
      call hydro_options_register(reg, p%hydro)
   end subroutine params_register

   !> read and validate a namelist file; ierr = 0 on success, else 2 with msg set
   !! overrides: 'group.key=value' items applied after the file (tdek --set)
   subroutine params_read(path, p, ierr, msg, overrides)
      character(len=*), intent(in) :: path
      type(params_t), target, intent(out) :: p
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      character(len=*), intent(in), optional :: overrides(:)
      type(option_registry_t) :: reg
      integer :: k
      call params_register(reg, p)
      call options_read_file(reg, path, ierr, msg)
      if (present(overrides)) then
         do k = 1, size(overrides)
            call options_apply_override(reg, overrides(k), ierr, msg)
         end do
      end if
      call options_check_ranges(reg, ierr, msg)
      call run_options_validate(p%run, ierr, msg)
      call freeze_options_validate(p%freeze, p%run%scene, p%run%dt_output, ierr, msg)
      call orbit_options_validate(p%orbit, ierr, msg)
      call integrator_options_validate(p%integrator, ierr, msg)
      call hydro_options_validate(p%hydro, ierr, msg)
      call validate_combinations(p, ierr, msg)
   end subroutine params_read

   !> the checks that span groups; derives units, t_unit_code and eta_orbit
   subroutine validate_combinations(p, ierr, msg)
      type(params_t), intent(inout) :: p
      integer, intent(inout) :: ierr
      character(len=*), intent(inout) :: msg
      class(spacetime_t), allocatable :: st
      integer :: status
      real(dp) :: available
      if (ierr /= 0) return
      call spacetime_create(p%blackhole%coords, p%blackhole%spin, st, status)
      if (len_trim(p%star%ic_file) > 0 .and. p%run%scene == 'tde') then
         if (.not. file_exists(p%star%ic_file)) &
            call option_fail('star.ic_file = '''//trim(p%star%ic_file)//''': file not found', ierr, msg)
      end if
      if (p%run%scene == 'geodesic' .or. p%run%scene == 'gas') then
         if (len_trim(p%particles%ic_file) == 0) then
            call option_fail('particles.ic_file: must name a file for scene '//trim(p%run%scene), ierr, msg)
         else if (.not. file_exists(p%particles%ic_file)) then
            call option_fail('particles.ic_file = '''//trim(p%particles%ic_file)//''': file not found', ierr, msg)
         end if
      end if
      if (st%singular_at_horizon() .and. .not. (p%accretion%accretion_margin > 0.0_dp)) &
         call option_fail('numerics.accretion_margin = 0 with blackhole.coords = '''//st%name()//''': '// &
                          st%name()//' is singular at the horizon, use a margin > 0', ierr, msg)
      if (abs(p%run%t_end)/p%run%dt_output > max_outputs) &
         call option_fail('run.dt_output = '//format_real(p%run%dt_output)//': the run would write '// &
                          format_real(abs(p%run%t_end)/p%run%dt_output)//' snapshots (at most '// &
                          format_real(max_outputs)//')', ierr, msg)
      if (p%run%scene == 'tde') call check_orbit(p, st, ierr, msg)
      if (p%run%scene == 'tde' .or. p%run%scene == 'relax') then
         available = available_memory_bytes()
         if (available > 0.0_dp .and. memory_estimate_bytes(p) > available) &
            call option_fail('star.n_particles = '//int_text(p%star%n_particles)//': needs about '// &
                             format_real(memory_estimate_bytes(p)/megabyte)//' MB, more than the '// &
                             format_real(available/megabyte)//' MB available', ierr, msg)
      end if
      if (p%timestep%eta_orbit == 0.0_dp) &
         p%timestep%eta_orbit = merge(eta_orbit_geodesic, eta_orbit_sph, p%run%scene == 'geodesic')
      p%units = geometric_units(p%blackhole%mass_msun)
      p%t_unit_code = time_unit_seconds(p%run%t_unit, p%units)/p%units%time_s
   end subroutine validate_combinations

   !> scene tde: the orbit exists and its pericentre lies outside the accretion radius
   !! (the same set-up the scene makes, so --check passes only what the run accepts)
   subroutine check_orbit(p, st, ierr, msg)
      type(params_t), intent(in) :: p
      class(spacetime_t), intent(in) :: st
      integer, intent(inout) :: ierr
      character(len=*), intent(inout) :: msg
      real(dp) :: r_t, r_p, r_acc, x(3), v(3)
      integer :: status
      if (ierr /= 0) return
      call tidal_radius(p%blackhole%mass_msun, p%star%mass_msun, p%star%radius_rsun, r_t, status)
      r_p = r_t/p%orbit%beta
      r_acc = (1.0_dp + p%accretion%accretion_margin)*st%horizon()
      if (.not. (r_p > r_acc)) then
         call option_fail('orbit.beta = '//format_real(p%orbit%beta)//': pericentre r_p = '//format_real(r_p)// &
                          ' M lies inside the accretion radius '//format_real(r_acc)//' M', ierr, msg)
         return
      end if
      call orbit_initial_state(st, r_p, p%orbit%eccentricity, p%orbit%theta_a_deg*degree, p%orbit%r0_rt*r_t, &
                               p%orbit%theta0_deg*degree, x, v, status)
      if (status /= orbit_ok) call option_fail('orbit: no initial state for these &orbit and &blackhole values: '// &
                                                trim(orbit_error_text(status)), ierr, msg)
   end subroutine check_orbit

   !> the engine's memory for the star of an SPH scene: the field table, the tree, scratch
   real(dp) function memory_estimate_bytes(p)
      type(params_t), intent(in) :: p
      memory_estimate_bytes = real(p%star%n_particles, dp)*real(sph_bytes_per_particle(p), dp)
   end function memory_estimate_bytes

   !> memory.f90's estimate per particle for the scene's features: the hole's flow splits
   !! steps (scene tde with hole substeps), the spacetime is relativistic (not 'newtonian')
   integer function sph_bytes_per_particle(p)
      type(params_t), intent(in) :: p
      class(spacetime_t), allocatable :: st
      logical :: has_bh, relativistic
      integer :: status
      has_bh = p%run%scene == 'tde'
      relativistic = .false.
      if (has_bh) then
         call spacetime_create(p%blackhole%coords, p%blackhole%spin, st, status)
         if (status == 0) relativistic = st%relativistic()
      end if
      sph_bytes_per_particle = memory_sph_bytes_per_particle(has_bh .and. p%integrator%hole_substeps, relativistic)
   end function sph_bytes_per_particle

   !> print every resolved parameter with its unit, and the derived units
   subroutine params_write(unit, p)
      integer, intent(in) :: unit
      type(params_t), intent(in) :: p
      type(params_t), target :: copy
      type(option_registry_t) :: reg
      character(len=200) :: lines(3)
      call params_register(reg, copy)
      copy = p
      write (lines(1), '("(1 ",a,") = ",es14.7," GM/c^3")') trim(p%run%t_unit), p%t_unit_code
      write (lines(2), '("(code length, time) = ",es14.7," cm, ",es14.7," s")') p%units%length_cm, p%units%time_s
      write (lines(3), '("(memory estimate) = ",f0.1," MB for the SPH star (",i0," B per particle)")') &
         memory_estimate_bytes(p)/megabyte, sph_bytes_per_particle(p)
      call options_write(reg, unit, [character(len=16) :: 'run', 'blackhole', 'star'], lines)
   end subroutine params_write

   !> the README's namelist table, from the declarations (tdek --doc)
   subroutine params_write_doc(unit)
      integer, intent(in) :: unit
      type(params_t), target :: defaults
      type(option_registry_t) :: reg
      call params_register(reg, defaults)
      call options_write_doc(reg, unit)
   end subroutine params_write_doc

   !> every option as JSON (tdek --options-json)
   subroutine params_write_json(unit)
      integer, intent(in) :: unit
      type(params_t), target :: defaults
      type(option_registry_t) :: reg
      call params_register(reg, defaults)
      call options_write_json(reg, unit)
   end subroutine params_write_json

   !> 'group.key = value' lines to full precision (what a checkpoint records)
   subroutine params_record(p, lines)
      type(params_t), intent(in) :: p
      character(len=record_len), allocatable, intent(out) :: lines(:)
      type(params_t), target :: copy
      type(option_registry_t) :: reg
      call params_register(reg, copy)
      copy = p
      call options_write_record(reg, lines)
   end subroutine params_record

   !> the physics options of p that differ from a record, as 'group.key (old -> new), ...'
   function params_compare(p, lines) result(diff)
      type(params_t), intent(in) :: p
      character(len=*), intent(in) :: lines(:)
      character(len=:), allocatable :: diff
      type(params_t), target :: copy
      type(option_registry_t) :: reg
      call params_register(reg, copy)
      copy = p
      diff = options_compare_record(reg, lines)
   end function params_compare

   !> the options a restart may change (declared with physics = .false. by their owners)
   function params_restartable_keys() result(keys)
      character(len=:), allocatable :: keys
      type(params_t), target :: defaults
      type(option_registry_t) :: reg
      call params_register(reg, defaults)
      keys = options_free_keys(reg)
   end function params_restartable_keys

end module params
