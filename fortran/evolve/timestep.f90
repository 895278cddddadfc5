!> timestep: the integer timeline of the block (power-of-two) individual timesteps.
!! Each synchronisation interval (between outputs) of length dt_sync is cut into
!! 2**max_level ticks; a particle on level l takes steps of 2**(max_level - l) ticks,
!! i.e. dt = dt_sync / 2**l. Integer ticks make synchronisation exact (as SWIFT's
!! timeline): outputs, checkpoints and t_end always fall on a common step boundary.
!! Intervals differ in length (the first, the last, the rest after a stop), so a level
!! means a step length only with its interval: the SPH scenes convert the levels at an
!! interval of another length (sph_evolve.f90 levels_for_interval).
!! Steps are aligned: a step of s ticks starts on a multiple of s (a step shortens at its
!! end, lengthens only on a boundary of the longer step: coarsest_allowed_level), so the
!! tick at which a particle's step began follows from its level and the clock
!! (step_start, next_step_end) and is not stored.
module timestep
   use kinds, only: dp, i8
   use options, only: option_registry_t
   implicit none
   private
   public :: ticks_per_sync, step_ticks, level_for_dt, coarsest_allowed_level, orbital_timestep
   public :: step_start, next_step_end

   !> the &numerics keys of the timestep criteria and the block hierarchy
   type, public :: timestep_options_t
      real(dp) :: eta_orbit = 0.0_dp   !< 0 = auto (params.f90 sets the scene's value)
      real(dp) :: courant = 0.3_dp
      real(dp) :: eta_force = 0.3_dp
      integer :: max_level = 40
      integer :: limiter_levels = 1    !< neighbours' levels differ by at most this (Saitoh & Makino 2009)
      logical :: global_timestep = .false.
   end type timestep_options_t
   public :: timestep_options_register

contains

   subroutine timestep_options_register(reg, o)
      type(option_registry_t), intent(inout) :: reg
      type(timestep_options_t), target, intent(inout) :: o
      call reg%add_real('numerics', 'eta_orbit', o%eta_orbit, '0', &
                        'orbital timestep criterion dt <= eta (r^3/M)^(1/2), for the steps and for the hole '// &
                        'substeps of SPH (numerics.hole_substeps); 0 = auto: 0.005 for `geodesic` (4th order), '// &
                        '0.02 for SPH scenes (docs/results/work-precision-tde.md)', ge='0', le='1')
      call reg%add_real('numerics', 'courant', o%courant, '0.3', 'Courant factor for SPH: dt <= C h / v_sig, '// &
                        'v_sig = max over neighbours of max(c_a, c_b) - 2 min(w_ab, 0) (Phantom''s convention)', &
                        gt='0', le='1')
      call reg%add_real('numerics', 'eta_force', o%eta_force, '0.3', 'force criterion dt <= eta (h/|a|)^(1/2); '// &
                        'with a hole, a is the star''s own (pressure, viscosity, self-gravity) acceleration, the '// &
                        'hole''s pull being left to eta_orbit', gt='0', le='1')
      call reg%add_int('numerics', 'max_level', o%max_level, '40', &
                       'deepest block-timestep level: dt >= dt_output / 2^max_level', ge='1', le='60')
      call reg%add_int('numerics', 'limiter_levels', o%limiter_levels, '1', &
                       'timestep limiter: no SPH neighbour of an active particle more than this many levels '// &
                       '(factors of 2 in dt) coarser (Saitoh & Makino 2009); docs/decisions/integrator.md', &
                       ge='1', le='8')
      call reg%add_logical('numerics', 'global_timestep', o%global_timestep, '.false.', &
                           'put every SPH particle on the smallest step (for comparisons with individual steps)')
   end subroutine timestep_options_register

   pure function ticks_per_sync(max_level) result(ticks)
      integer, intent(in) :: max_level
      integer(i8) :: ticks
      ticks = ishft(1_i8, max_level)
   end function ticks_per_sync

   pure function step_ticks(level, max_level) result(ticks)
      integer, intent(in) :: level, max_level
      integer(i8) :: ticks
      ticks = ishft(1_i8, max_level - level)
   end function step_ticks

   !> the tick at which the current step of a particle on level began, seen at tick >= 1
   !! once the clock has moved to tick and before the steps that end there reopen: the
   !! last multiple of the step before tick (its step ends at tick or later)
   pure function step_start(tick, level, max_level) result(start)
      integer(i8), intent(in) :: tick
      integer, intent(in) :: level, max_level
      integer(i8) :: start, s
      s = step_ticks(level, max_level)
      start = ((tick - 1)/s)*s
   end function step_start

   !> the tick at which the step of a particle on level ends, seen at tick >= 0 once the
   !! steps that ended there have reopened: the first multiple of the step after tick
   pure function next_step_end(tick, level, max_level) result(finish)
      integer(i8), intent(in) :: tick
      integer, intent(in) :: level, max_level
      integer(i8) :: finish, s
      s = step_ticks(level, max_level)
      finish = (tick/s + 1)*s
   end function next_step_end

   !> the smallest level l with dt_sync / 2**l <= dt_wanted (capped at max_level + 1,
   !! which callers treat as "the step is too short for the hierarchy")
   pure function level_for_dt(dt_sync, dt_wanted, max_level) result(level)
      real(dp), intent(in) :: dt_sync, dt_wanted
      integer, intent(in) :: max_level
      integer :: level
      if (.not. (dt_wanted > 0.0_dp)) then
         level = max_level + 1
         return
      end if
      level = max(0, ceiling(log(dt_sync/dt_wanted)/log(2.0_dp) - 1.0e-12_dp))
      level = min(level, max_level + 1)
   end function level_for_dt

   !> a step may lengthen only to a level whose step boundary the particle sits on
   pure function coarsest_allowed_level(tick, wanted, current, max_level) result(level)
      integer(i8), intent(in) :: tick
      integer, intent(in) :: wanted, current, max_level
      integer :: level
      level = current
      do while (level > wanted)
         if (modulo(tick, step_ticks(level - 1, max_level)) /= 0) exit
         level = level - 1
      end do
   end function coarsest_allowed_level

   !> orbital criterion near the hole: a fraction eta of (r^3 / M)^(1/2), M = 1
   pure function orbital_timestep(eta, r) result(dt)
      real(dp), intent(in) :: eta, r
      real(dp) :: dt
      dt = eta*sqrt(r**3)
   end function orbital_timestep

end module timestep
