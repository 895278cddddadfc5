!> energy_freeze: the opt-in end condition of scene tde (&run stop_when_frozen): stop once
!! the debris' specific-energy distribution has frozen, so that Mdot can be read off it
!! (Tejeda et al. 2017, Sec. 5.2, run to 2.5 d after pericentre for this reason).
!! At every output at or after pericentre it measures, over the present particles,
!!   - the energy spread Delta E / E_ref: the particles sorted by eps, the
!!     n_cut = floor(N (1 - 0.98)/2) lowest and highest dropped, Delta E = eps[N-1-n_cut] - eps[n_cut];
!!   - dM/dE: the mass fractions in fixed bins of (eps - eps_orbit)/E_ref, bin_width wide over
!!     [-bin_range, bin_range], with one more bin below and one above for the rest;
!! eps being the specific orbital energy relative to the hole (E - 1 with E = -u_t where the
!! spacetime is relativistic, v^2/2 - 1/r Newtonian), eps_orbit that of the star's
!! centre-of-mass orbit and E_ref = G M R*/r_t^2: the definitions of pytdek.boundness
!! (docs/decisions/analysis-definitions.md). The run is frozen at an output when, against the
!! newest earlier measure at least freeze_interval older (itself at or after pericentre),
!!   |Delta(Delta E)| / Delta E < tolerance  and  (1/2) sum |Delta f_bin| < tolerance
!! (the second: the mass fraction that changed bin, the total-variation distance).
!! The measures still needed are packed into the checkpoint (freeze_pack / freeze_unpack),
!! so that a restarted run compares against the same earlier outputs.
!! Units: G = c = M_bh = 1.
module energy_freeze
   use kinds, only: dp
   use options, only: option_registry_t, option_fail, format_real
   use particles, only: particles_t
   use spacetime_interface, only: spacetime_t
   use sorting, only: sort_index
   implicit none
   private

   !> the fraction of the particles inside the energy spread (pytdek.boundness.energy_spread)
   real(dp), parameter, public :: spread_fraction = 0.98_dp
   !> histogram bins of (eps - eps_orbit)/E_ref: width and half-range (100 bins, plus two)
   real(dp), parameter, public :: bin_width = 0.1_dp, bin_range = 5.0_dp
   integer, parameter, public :: n_inner_bins = 100, n_bins = n_inner_bins + 2
   !> outputs within this fraction of dt_output of each other count as the same time
   real(dp), parameter :: time_slack = 1.0e-9_dp
   !> the layout version of the packed history (the first entry of the packed array)
   real(dp), parameter :: pack_version = 1.0_dp
   integer, parameter :: pack_header = 2, entry_size = n_bins + 2

   !> the &run keys of the end condition (times in run.t_unit)
   type, public :: freeze_options_t
      logical :: stop_when_frozen = .false.
      real(dp) :: freeze_tolerance = 0.01_dp
      real(dp) :: freeze_interval = 0.5_dp
   end type freeze_options_t

   !> one output's measure
   type, public :: freeze_measure_t
      real(dp) :: time = 0.0_dp                !< code time since pericentre
      real(dp) :: spread = 0.0_dp              !< Delta E / E_ref
      real(dp) :: fractions(n_bins) = 0.0_dp   !< mass fractions: below, the inner bins, above
   end type freeze_measure_t

   !> the state of the test in a run: its settings and the measures still needed
   type, public :: freeze_state_t
      logical :: enabled = .false.
      real(dp) :: tolerance = 0.0_dp
      real(dp) :: interval = 0.0_dp       !< code units
      real(dp) :: e_ref = 0.0_dp          !< G M R*/r_t^2, code units
      real(dp) :: eps_orbit = 0.0_dp      !< the centre-of-mass orbit's specific energy
      integer :: n_kept = 0
      type(freeze_measure_t), allocatable :: kept(:)
   end type freeze_state_t

   !> the outcome of one check
   type, public :: freeze_verdict_t
      logical :: compared = .false.       !< an earlier measure old enough existed
      logical :: frozen = .false.
      real(dp) :: since = 0.0_dp          !< the time of that measure since pericentre
      real(dp) :: spread = 0.0_dp, spread_change = 0.0_dp, histogram_change = 0.0_dp
   end type freeze_verdict_t

   public :: freeze_options_register, freeze_options_validate, freeze_setup, specific_energy, freeze_measure, freeze_check, &
             freeze_pack, freeze_unpack

contains

   subroutine freeze_options_register(reg, o)
      type(option_registry_t), intent(inout) :: reg
      type(freeze_options_t), target, intent(inout) :: o
      call reg%add_logical('run', 'stop_when_frozen', o%stop_when_frozen, '.false.', &
                           'scene `tde`: stop (final snapshot, checkpoint, exit 0) at the first output at or '// &
                           'after pericentre where Delta E/E_ref and the dM/dE histogram (bins of 0.1 E_ref) '// &
                           'changed by less than `freeze_tolerance` over `freeze_interval` '// &
                           '(docs/decisions/auto-stop.md)', physics=.false.)
      call reg%add_real('run', 'freeze_tolerance', o%freeze_tolerance, '0.01', &
                        'with `stop_when_frozen`: the largest relative change of Delta E and the largest '// &
                        'mass fraction changing histogram bin, over `freeze_interval`', gt='0', lt='1', &
                        physics=.false.)
      call reg%add_real('run', 'freeze_interval', o%freeze_interval, '0.5', &
                        'with `stop_when_frozen`: the interval over which the change is measured (between '// &
                        'outputs, so at least `dt_output`)', unit='t_unit', gt='0', physics=.false.)
   end subroutine freeze_options_register

   !> the combinations with &run: scene tde only, an interval of at least one output interval
   subroutine freeze_options_validate(o, scene, dt_output, ierr, msg)
      type(freeze_options_t), intent(in) :: o
      character(len=*), intent(in) :: scene
      real(dp), intent(in) :: dt_output
      integer, intent(inout) :: ierr
      character(len=*), intent(inout) :: msg
      if (.not. o%stop_when_frozen) return
      if (scene /= 'tde') &
         call option_fail('run.stop_when_frozen: only for scene tde (the debris of a disruption), not '// &
                          trim(scene), ierr, msg)
      if (o%freeze_interval < dt_output*(1.0_dp - time_slack)) &
         call option_fail('run.freeze_interval = '//format_real(o%freeze_interval)//': shorter than run.dt_output = '// &
                          format_real(dt_output)//'; the test compares outputs, so give at least dt_output', ierr, msg)
   end subroutine freeze_options_validate

   !> the state of a run's test; interval in code units, e_ref and eps_orbit as above
   subroutine freeze_setup(state, o, interval, e_ref, eps_orbit)
      type(freeze_state_t), intent(out) :: state
      type(freeze_options_t), intent(in) :: o
      real(dp), intent(in) :: interval, e_ref, eps_orbit
      state%enabled = o%stop_when_frozen
      state%tolerance = o%freeze_tolerance
      state%interval = interval
      state%e_ref = e_ref
      state%eps_orbit = eps_orbit
      state%n_kept = 0
      allocate (state%kept(0))
   end subroutine freeze_setup

   !> the specific orbital energy relative to the hole of one state (x, v); ierr /= 0 where
   !! the spacetime has no constants there
   pure subroutine specific_energy(st, x, v, eps, ierr)
      class(spacetime_t), intent(in) :: st
      real(dp), intent(in) :: x(3), v(3)
      real(dp), intent(out) :: eps
      integer, intent(out) :: ierr
      real(dp) :: energy, lz, carter
      call st%constants_of_motion(x, v, energy, lz, carter, ierr)
      eps = energy
      ! relativistic: E = -u_t includes the rest mass; newtonian: v^2/2 - 1/r already
      if (st%relativistic()) eps = energy - 1.0_dp
   end subroutine specific_energy

   !> the measure of the present particles at code time `time` since pericentre;
   !! ierr /= 0 (and no measure) when a particle has no constants of motion
   subroutine freeze_measure(state, st, parts, time, m, ierr)
      type(freeze_state_t), intent(in) :: state
      class(spacetime_t), intent(in) :: st
      type(particles_t), intent(in) :: parts
      real(dp), intent(in) :: time
      type(freeze_measure_t), intent(out) :: m
      integer, intent(out) :: ierr
      real(dp), allocatable :: eps(:)
      integer, allocatable :: order(:)
      integer :: n, k, n_cut, bin, status
      real(dp) :: total, x
      n = parts%n
      m%time = time
      ierr = 0
      if (n == 0) then
         ierr = 1
         return
      end if
      allocate (eps(n), order(n))
      !$omp parallel do private(status) reduction(max:ierr)
      do k = 1, n
         call specific_energy(st, parts%pos(:, k), parts%vel(:, k), eps(k), status)
         ierr = max(ierr, abs(status))
      end do
      !$omp end parallel do
      if (ierr /= 0) return
      call sort_index(eps, order)
      ! whole particles inside each tail; the 1e-9 absorbs the rounding of 1 - fraction
      n_cut = floor(real(n, dp)*(1.0_dp - spread_fraction)/2.0_dp + 1.0e-9_dp)
      m%spread = (eps(order(n - n_cut)) - eps(order(n_cut + 1)))/state%e_ref
      m%fractions = 0.0_dp
      total = 0.0_dp
      do k = 1, n
         x = (eps(k) - state%eps_orbit)/state%e_ref
         if (x < -bin_range) then
            bin = 1
         else if (x >= bin_range) then
            bin = n_bins
         else
            bin = 2 + min(int((x + bin_range)/bin_width), n_inner_bins - 1)
         end if
         m%fractions(bin) = m%fractions(bin) + parts%mass(k)
         total = total + parts%mass(k)
      end do
      m%fractions = m%fractions/total
   end subroutine freeze_measure

   !> record the measure m (an output at or after pericentre) and compare it with the newest
   !! kept measure at least state%interval older; measures no longer needed are dropped
   subroutine freeze_check(state, m, dt_output, verdict)
      type(freeze_state_t), intent(inout) :: state
      type(freeze_measure_t), intent(in) :: m
      real(dp), intent(in) :: dt_output
      type(freeze_verdict_t), intent(out) :: verdict
      integer :: k, ref
      ref = 0
      do k = 1, state%n_kept
         if (state%kept(k)%time <= m%time - state%interval + time_slack*dt_output) ref = k
      end do
      verdict%spread = m%spread
      if (ref > 0) then
         verdict%compared = .true.
         verdict%since = state%kept(ref)%time
         verdict%spread_change = abs(m%spread - state%kept(ref)%spread)/max(state%kept(ref)%spread, tiny(1.0_dp))
         verdict%histogram_change = 0.5_dp*sum(abs(m%fractions - state%kept(ref)%fractions))
         verdict%frozen = verdict%spread_change < state%tolerance .and. verdict%histogram_change < state%tolerance
      end if
      ! a later check compares against kept(ref) or newer only
      state%kept = [state%kept(max(ref, 1):state%n_kept), m]
      state%n_kept = size(state%kept)
   end subroutine freeze_check

   !> the kept measures as one real array for the checkpoint
   subroutine freeze_pack(state, packed)
      type(freeze_state_t), intent(in) :: state
      real(dp), allocatable, intent(out) :: packed(:)
      integer :: k, at
      allocate (packed(pack_header + entry_size*state%n_kept))
      packed(1) = pack_version
      packed(2) = real(state%n_kept, dp)
      do k = 1, state%n_kept
         at = pack_header + (k - 1)*entry_size
         packed(at + 1) = state%kept(k)%time
         packed(at + 2) = state%kept(k)%spread
         packed(at + 3:at + entry_size) = state%kept(k)%fractions
      end do
   end subroutine freeze_pack

   !> the kept measures from freeze_pack's array; ierr = 2 when it is not such an array
   subroutine freeze_unpack(state, packed, ierr)
      type(freeze_state_t), intent(inout) :: state
      real(dp), intent(in) :: packed(:)
      integer, intent(out) :: ierr
      integer :: k, at, n_kept
      ierr = 2
      if (size(packed) < pack_header) return
      if (packed(1) /= pack_version) return
      n_kept = nint(packed(2))
      if (n_kept < 0 .or. size(packed) /= pack_header + entry_size*n_kept) return
      deallocate (state%kept)
      allocate (state%kept(n_kept))
      do k = 1, n_kept
         at = pack_header + (k - 1)*entry_size
         state%kept(k)%time = packed(at + 1)
         state%kept(k)%spread = packed(at + 2)
         state%kept(k)%fractions = packed(at + 3:at + entry_size)
      end do
      state%n_kept = n_kept
      ierr = 0
   end subroutine freeze_unpack

end module energy_freeze
