!> relax_shift: relaxation of a star by displacement at fixed entropy (scene relax,
!! &relax method = 'shift'; docs/decisions/star-relaxation-shift.md).
!!
!! The idea is that of Phantom's relax-o-matic (Lau et al. 2022, MNRAS 516, 4669), written
!! here from its description: every iteration evaluates density, pressure and self-gravity
!! of all particles at their current positions, with no viscosity (the SPH sums see the
!! particles at rest) and the specific entropy held at the star's K
!! (u = K rho^(gamma-1)/(gamma-1), as in the damped relaxation), and moves each particle by
!!     dx_i = v_i tau_i,   v_i <- beta_i v_i + a_i tau_i,   beta_i = max(0, 1 - k tau_i),
!!     tau_i = dt_i / sqrt(2),   dt_i = min(C h_i / c_s,i , C (h_i / |a_i|)^(1/2)),
!! with C = shift_courant (not &numerics courant: the relaxed star, and so the star cache,
!! must not depend on the evolution's step factors), k = &relax shift_damping per t_dyn
!! (in sph_config_t damping), and
!! |dx_i| at most max_shift_fraction h_i. With v = 0 before every kick (k tau >= 1) this is
!! the plain shift dx = 1/2 a dt^2 of a particle starting at rest: a preconditioned
!! gradient descent that relaxes the local (lattice) modes, of frequency ~c_s/h, in a few
!! iterations but leaves the global ones (the star's fundamental mode, omega ~ 2/t_dyn)
!! almost where the placement put them. The memory beta (heavy-ball momentum; damped
!! dynamics on each particle's own step, without viscosity and with global iterations)
!! brings the global modes down too, at k near their critical damping. The fixed point is
!! a = 0, v = 0: the SPH hydrostatic equilibrium of that entropy.
!!
!! The run's clock advances by the global step min_i tau_i per iteration, so that t_end and
!! the output cadence of the namelist keep a meaning (an upper bound on the iterations).
!! Convergence: after shift_min_time of that clock (the global modes decay as
!! exp(-k t / 2)), the run stops once the mass-weighted rms of |dx_i| / h_i of one
!! iteration (before the cap) is below &relax shift_stop.
module relax_shift
   use kinds, only: dp
   use particles, only: particles_t
   use tree, only: tree_t
   use sph_evolve, only: sph_config_t, evaluate_forces, force_acceleration
   use eos, only: eos_sound_speed
   use timing
   use signals, only: signal_received
   implicit none
   private

   !> no displacement longer than this fraction of h in one iteration (a particle of a
   !! badly placed star must not jump past its neighbours)
   real(dp), parameter :: max_shift_fraction = 0.2_dp
   !> the step factor C of dt_i: the displacement grows as C^2; measured at N = 1e3 and 1e4
   !! (docs/decisions/star-relaxation-shift.md): 0.3 (the evolution's Courant factor) needs
   !! about 60 iterations to reach the rms shift that 0.9 reaches in 10
   real(dp), parameter :: shift_courant = 0.9_dp
   !> tau = dt / sqrt(2): a kick a tau and a drift of tau from rest move 1/2 a dt^2
   real(dp), parameter :: inverse_sqrt2 = 0.70710678118654752_dp
   !> no convergence before this much of the clock (t_dyn): with k = 4 the global modes
   !! have then fallen by e^-2 (docs/decisions/star-relaxation-shift.md)
   real(dp), parameter, public :: shift_min_time = 1.0_dp

   !> where a shift relaxation stands between iterations
   type, public :: shift_state_t
      !> the forces and the wanted displacements (parts%vhalf) belong to the current positions
      logical :: measured = .false.
      logical :: converged = .false.
      real(dp) :: rms = huge(1.0_dp)       !< mass-weighted rms |dx|/h of the last measurement
      real(dp) :: dt_global = 0.0_dp       !< min_i tau_i of the last measurement
      integer :: iterations = 0            !< displacements applied so far in this run
      real(dp) :: clock = 0.0_dp           !< the clock's advance so far in this run (a restart starts anew)
   end type shift_state_t

   public :: relax_shift_interval, relax_shift_measure, relax_shift_apply

contains

   !> shift iterations until the clock has advanced by dt_sync or the star has converged
   !! (rms |dx|/h < shift_stop after shift_min_time: state%converged, the particles left at the measured
   !! positions); elapsed: the clock's advance, less than dt_sync also when a stop was
   !! requested (SIGTERM, SIGINT: the run loop checkpoints and stops after the current
   !! iteration). ierr /= 0: the force evaluation failed (msg)
   subroutine relax_shift_interval(cfg, parts, t, timer, dt_sync, shift_stop, state, elapsed, ierr, msg)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      type(tree_t), intent(inout) :: t
      type(timing_t), intent(inout) :: timer
      real(dp), intent(in) :: dt_sync, shift_stop
      type(shift_state_t), intent(inout) :: state
      real(dp), intent(out) :: elapsed
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      elapsed = 0.0_dp
      ierr = 0
      msg = ''
      do while (elapsed < dt_sync)
         if (.not. state%measured) then
            call relax_shift_measure(cfg, parts, t, timer, state%rms, state%dt_global, ierr, msg)
            if (ierr /= 0) return
            state%measured = .true.
         end if
         state%converged = state%rms < shift_stop .and. state%clock >= shift_min_time
         ! no particle with pressure or force: nothing would ever move, the star is what it is
         if (.not. (state%dt_global > 0.0_dp)) state%converged = .true.
         if (state%converged) return
         call relax_shift_apply(parts)
         state%measured = .false.
         state%iterations = state%iterations + 1
         state%clock = state%clock + min(state%dt_global, dt_sync - elapsed)
         elapsed = elapsed + min(state%dt_global, dt_sync - elapsed)
         timer%steps = timer%steps + 1
         timer%particle_updates = timer%particle_updates + parts%n
         if (signal_received() /= 0) return
      end do
   end subroutine relax_shift_interval

   !> forces of every particle at the current positions (entropy K, no viscosity), the
   !! damped kick of its velocity and its wanted displacement v tau (in parts%vhalf, before
   !! the cap), their mass-weighted rms in units of h, and the global step min tau_i
   subroutine relax_shift_measure(cfg, parts, t, timer, rms, dt_global, ierr, msg)
      type(sph_config_t), intent(in) :: cfg
      type(particles_t), intent(inout) :: parts
      type(tree_t), intent(inout) :: t
      type(timing_t), intent(inout) :: timer
      real(dp), intent(out) :: rms, dt_global
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      integer :: k, n
      real(dp) :: dt, tau, amag, cs, sum_m, sum_m2
      n = parts%n
      rms = huge(1.0_dp)
      dt_global = 0.0_dp
      parts%vpred(:, 1:n) = 0.0_dp   ! the SPH sums see the particles at rest: no viscosity
      parts%active(1:n) = .true.
      call evaluate_forces(cfg, parts, t, timer, .true., 0.0_dp, ierr, msg)
      if (ierr /= 0) return
      call timer_start(timer, part_timestep)
      dt_global = huge(1.0_dp)
      sum_m = 0.0_dp
      sum_m2 = 0.0_dp
      !$omp parallel do schedule(static) private(dt, tau, amag, cs) reduction(min:dt_global) &
      !$omp reduction(+:sum_m, sum_m2)
      do k = 1, n
         parts%acc(:, k) = force_acceleration(cfg, parts, k)
         amag = norm2(parts%acc(:, k))
         cs = eos_sound_speed(cfg%gamma, parts%u(k))
         dt = huge(1.0_dp)
         if (cs > 0.0_dp) dt = shift_courant*parts%h(k)/cs
         if (amag > 0.0_dp) dt = min(dt, shift_courant*sqrt(parts%h(k)/amag))
         if (dt == huge(1.0_dp)) dt = 0.0_dp   ! no pressure and no force: nothing moves it
         tau = inverse_sqrt2*dt
         parts%vel(:, k) = max(0.0_dp, 1.0_dp - cfg%damping*tau)*parts%vel(:, k) + tau*parts%acc(:, k)
         parts%vhalf(:, k) = tau*parts%vel(:, k)
         if (tau > 0.0_dp) dt_global = min(dt_global, tau)
         sum_m = sum_m + parts%mass(k)
         sum_m2 = sum_m2 + parts%mass(k)*(norm2(parts%vhalf(:, k))/parts%h(k))**2
      end do
      !$omp end parallel do
      rms = sqrt(sum_m2/max(sum_m, tiny(1.0_dp)))
      if (dt_global == huge(1.0_dp)) dt_global = 0.0_dp
      call timer_stop(timer, part_timestep)
   end subroutine relax_shift_measure

   !> move every particle by its wanted displacement (parts%vhalf of relax_shift_measure),
   !! capped at max_shift_fraction h (its velocity with it), less the mass-weighted mean
   !! (the centre of mass stays)
   subroutine relax_shift_apply(parts)
      type(particles_t), intent(inout) :: parts
      integer :: k, n
      real(dp) :: length, cap, mean(3), mx, my, mz
      n = parts%n
      mx = 0.0_dp
      my = 0.0_dp
      mz = 0.0_dp
      !$omp parallel do schedule(static) private(length, cap) reduction(+:mx, my, mz)
      do k = 1, n
         length = norm2(parts%vhalf(:, k))
         cap = max_shift_fraction*parts%h(k)
         if (length > cap) then
            parts%vhalf(:, k) = parts%vhalf(:, k)*(cap/length)
            parts%vel(:, k) = parts%vel(:, k)*(cap/length)
         end if
         mx = mx + parts%mass(k)*parts%vhalf(1, k)
         my = my + parts%mass(k)*parts%vhalf(2, k)
         mz = mz + parts%mass(k)*parts%vhalf(3, k)
      end do
      !$omp end parallel do
      mean = [mx, my, mz]/sum(parts%mass(1:n))
      !$omp parallel do schedule(static)
      do k = 1, n
         parts%pos(:, k) = parts%pos(:, k) + parts%vhalf(:, k) - mean
      end do
      !$omp end parallel do
   end subroutine relax_shift_apply

end module relax_shift
