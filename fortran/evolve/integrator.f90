!> integrator: the second-order kick-drift-kick step for velocity-dependent
!! accelerations, and its fourth-order composition.
!!
!!   v_half  = v_n + dt/2 a(x_n, v_n)                         (explicit)
!!   x_{n+1} = x_n + dt v_half
!!   v_{n+1} = v_half + dt/2 a(x_{n+1}, v_{n+1})              (implicit, fixed point)
!!
!! The scheme maps into itself under (n <-> n+1, dt -> -dt), so it is time-symmetric and
!! second order although a depends on v (plain leapfrog with an explicit last kick is
!! only first order then). The fixed-point iteration costs metric evaluations only:
!! the SPH force covector is held fixed (see docs/decisions/integrator.md).
!! The fourth-order step composes three such steps with Yoshida's (1990) weights.
!!
!! With &numerics hole_substeps (sph_evolve.f90) an SPH particle's step is split (Strang):
!! a half kick of the force's part of the acceleration, the hole's geodesic flow over the
!! step on fourth-order substeps (hole_flow), and the closing half kick of the force's part
!! (implicit_kick with force_part), implicit in v. Eq. (3.16) is linear in F at fixed (x, v), so the force's
!! part is a(x, v, F) - a(x, v, 0) (docs/decisions/hole-substeps.md).
module integrator
   use kinds, only: dp
   use options, only: option_registry_t, option_fail
   use spacetime_interface, only: spacetime_t
   implicit none
   private

   !> the &numerics keys of the integrator
   type, public :: integrator_options_t
      real(dp) :: kick_tolerance = 1.0e-13_dp
      integer :: order = 0   !< 0 = auto (4 for geodesic, 2 for SPH), 2 or 4
      !> SPH scenes with a hole: the hole's part of the acceleration on substeps of each step
      logical :: hole_substeps = .true.
   end type integrator_options_t
   public :: integrator_options_register, integrator_options_validate

   integer, parameter :: max_kick_iterations = 30
   real(dp), parameter :: yoshida_w1 = 1.0_dp/(2.0_dp - 2.0_dp**(1.0_dp/3.0_dp))
   real(dp), parameter :: yoshida_w0 = 1.0_dp - 2.0_dp*yoshida_w1

   !> substeps of the hole's flow in one SPH step: at most this many (near the horizon)
   integer, parameter, public :: max_hole_substeps = 1024

   public :: implicit_kick, kdk_step, kdk4_step, hole_flow

contains

   subroutine integrator_options_register(reg, o)
      type(option_registry_t), intent(inout) :: reg
      type(integrator_options_t), target, intent(inout) :: o
      call reg%add_real('numerics', 'kick_tolerance', o%kick_tolerance, '1.0e-13', &
                        'relative tolerance of the implicit (velocity-dependent) half kick', gt='0', lt='1e-3')
      call reg%add_int('numerics', 'order', o%order, '0', &
                       'integrator order: 0 = auto (4 for `geodesic`, 2 for SPH), 2 or 4', ge='0', le='4')
      call reg%add_logical('numerics', 'hole_substeps', o%hole_substeps, '.true.', &
                           'SPH with a hole: split each step into half kicks of the star''s own forces around the '// &
                           'hole''s geodesic flow, integrated on 4th-order substeps of at most eta_orbit (r^3/M)^(1/2); '// &
                           'the step itself is then not limited by eta_orbit (docs/decisions/hole-substeps.md)')
   end subroutine integrator_options_register

   subroutine integrator_options_validate(o, ierr, msg)
      type(integrator_options_t), intent(in) :: o
      integer, intent(inout) :: ierr
      character(len=*), intent(inout) :: msg
      character(len=8) :: num
      write (num, '(i0)') o%order
      if (.not. any(o%order == [0, 2, 4])) &
         call option_fail('numerics.order = '//trim(num)//': must be 0 (auto), 2 or 4', ierr, msg)
   end subroutine integrator_options_validate

   !> v_new = v_half + half_dt a(x, v_new): fixed-point iteration from v_guess to relative
   !! tolerance tol. The iterate is accepted with the acceleration evaluated at the previous
   !! one, which differs from it by at most tol (no extra evaluation). An acceleration that
   !! does not depend on v (velocity_dependent = .false.: Newtonian) needs one evaluation.
   !! ok = .false. when it does not converge or leaves the light cone.
   subroutine implicit_kick(st, x, v_half, v_guess, velocity_dependent, force, half_dt, tol, &
                            v_new, a_new, lorentz, ok, n_eval, force_part)
      class(spacetime_t), intent(in) :: st
      real(dp), intent(in) :: x(3), v_half(3), v_guess(3), force(0:3), half_dt, tol
      logical, intent(in) :: velocity_dependent
      real(dp), intent(out) :: v_new(3), a_new(3), lorentz
      logical, intent(out) :: ok
      integer, intent(inout) :: n_eval
      !> .true.: kick with the force's part alone, a(x, v, F) - a(x, v, 0) (the closing kick of
      !! a split step, after the hole's flow); a_new is still the whole acceleration
      logical, intent(in), optional :: force_part
      real(dp), parameter :: no_force(0:3) = 0.0_dp
      real(dp) :: v_next(3), change, a_hole(3), lorentz_hole
      integer :: iteration
      logical :: split
      split = .false.
      if (present(force_part)) split = force_part
      v_new = v_guess
      ok = .false.
      do iteration = 1, max_kick_iterations
         call st%acceleration(x, v_new, force, a_new, lorentz)
         n_eval = n_eval + 1
         if (.not. (lorentz > 0.0_dp .and. all(abs(a_new) <= huge(1.0_dp)))) return
         if (split) then
            call st%acceleration(x, v_new, no_force, a_hole, lorentz_hole)
            n_eval = n_eval + 1
            if (.not. all(abs(a_hole) <= huge(1.0_dp))) return
            v_next = v_half + half_dt*(a_new - a_hole)
         else
            v_next = v_half + half_dt*a_new
         end if
         change = maxval(abs(v_next - v_new))
         v_new = v_next
         ! a(x) alone: a_new is already the acceleration at v_new
         if (.not. velocity_dependent .or. change <= tol*(maxval(abs(v_new)) + tol)) then
            ok = .true.
            return
         end if
      end do
   end subroutine implicit_kick

   !> one second-order step of a test particle (force = 0) or of a particle with a frozen
   !! force covector; a holds a(x, v) on entry and on exit
   subroutine kdk_step(st, x, v, a, lorentz, force, dt, tol, ok, n_eval)
      class(spacetime_t), intent(in) :: st
      real(dp), intent(in) :: force(0:3), dt, tol
      real(dp), intent(inout) :: x(3), v(3), a(3), lorentz
      logical, intent(out) :: ok
      integer, intent(inout) :: n_eval
      real(dp) :: v_half(3), x_new(3), v_new(3), a_new(3), lorentz_new
      v_half = v + 0.5_dp*dt*a
      x_new = x + dt*v_half
      ! guess: the half kick with the old acceleration
      call implicit_kick(st, x_new, v_half, v_half + 0.5_dp*dt*a, .true., force, 0.5_dp*dt, tol, &
                         v_new, a_new, lorentz_new, ok, n_eval)
      if (.not. ok) return
      x = x_new
      v = v_new
      a = a_new
      lorentz = lorentz_new
   end subroutine kdk_step

   !> fourth order: steps of w1 dt, w0 dt, w1 dt (w0 < 0); all-or-nothing on failure
   subroutine kdk4_step(st, x, v, a, lorentz, force, dt, tol, ok, n_eval)
      class(spacetime_t), intent(in) :: st
      real(dp), intent(in) :: force(0:3), dt, tol
      real(dp), intent(inout) :: x(3), v(3), a(3), lorentz
      logical, intent(out) :: ok
      integer, intent(inout) :: n_eval
      real(dp) :: xs(3), vs(3), as(3), ls
      xs = x; vs = v; as = a; ls = lorentz
      call kdk_step(st, xs, vs, as, ls, force, yoshida_w1*dt, tol, ok, n_eval)
      if (ok) call kdk_step(st, xs, vs, as, ls, force, yoshida_w0*dt, tol, ok, n_eval)
      if (ok) call kdk_step(st, xs, vs, as, ls, force, yoshida_w1*dt, tol, ok, n_eval)
      if (.not. ok) return
      x = xs; v = vs; a = as; lorentz = ls
   end subroutine kdk4_step

   !> the hole's flow alone (force = 0) over dt: n fourth-order steps; a holds the geodesic
   !! acceleration a(x, v) on entry and on exit; ok = .false. (state undefined) on failure
   subroutine hole_flow(st, x, v, a, lorentz, dt, n, tol, ok, n_eval)
      class(spacetime_t), intent(in) :: st
      real(dp), intent(in) :: dt, tol
      integer, intent(in) :: n
      real(dp), intent(inout) :: x(3), v(3), a(3), lorentz
      logical, intent(out) :: ok
      integer, intent(inout) :: n_eval
      real(dp), parameter :: no_force(0:3) = 0.0_dp
      integer :: j
      ok = .true.
      do j = 1, n
         call kdk4_step(st, x, v, a, lorentz, no_force, dt/real(n, dp), tol, ok, n_eval)
         if (.not. ok) return
      end do
   end subroutine hole_flow

end module integrator
