!> signals: SIGTERM and SIGINT set a flag instead of killing the run; the scenes check it
!! at every synchronisation point, write a checkpoint and exit with status 128 + signal,
!! so a queue's time limit or a Ctrl-C never loses more than one output interval.
!! SIGXFSZ is ignored: a write past a file-size limit fails like a full disk.
!! Test hook: with the environment variable TDEK_STOP_AFTER_SUBSTEPS = n (n > 0) an SPH
!! run stops as if SIGTERM arrived in its n-th substep and the rest of the interval were
!! long (stop_hook_fired: sph_evolve.f90 stop_here does not finish the interval), so that
!! a stop can be placed on a chosen substep (benchmarks/signal_restart_tde.py,
!! tests/test_data_safety.py).
module signals
   use, intrinsic :: iso_c_binding, only: c_int, c_funptr, c_funloc
   use, intrinsic :: iso_fortran_env, only: error_unit
   implicit none
   private

   integer(c_int), parameter :: sigint = 2, sigterm = 15
   integer, volatile, save :: received = 0
   !> the test hook's substep (0: none) and the substeps counted so far
   integer, save :: stop_after_substeps = 0, substeps_seen = 0
   character(len=*), parameter :: stop_hook_variable = 'TDEK_STOP_AFTER_SUBSTEPS'

   interface
      subroutine c_ignore_file_size_signal() bind(c, name='tdek_ignore_file_size_signal')
      end subroutine c_ignore_file_size_signal
      function c_signal(signum, handler) bind(c, name='signal') result(previous)
         import :: c_int, c_funptr
         integer(c_int), value :: signum
         type(c_funptr), value :: handler
         type(c_funptr) :: previous
      end function c_signal
   end interface

   public :: signals_install, signal_received, signals_count_substep, stop_hook_fired

contains

   subroutine on_signal(signum) bind(c)
      integer(c_int), value :: signum
      received = int(signum)
   end subroutine on_signal

   subroutine signals_install()
      type(c_funptr) :: previous
      previous = c_signal(sigterm, c_funloc(on_signal))
      previous = c_signal(sigint, c_funloc(on_signal))
      ! a file-size limit makes writes fail (reported, the partial file removed), not SIGXFSZ
      call c_ignore_file_size_signal()
      call read_stop_hook()
   end subroutine signals_install

   !> TDEK_STOP_AFTER_SUBSTEPS: a positive integer, or the run stops at once with a message
   subroutine read_stop_hook()
      character(len=32) :: text
      integer :: length, status, ios
      call get_environment_variable(stop_hook_variable, text, length, status)
      if (status == 1) return   ! not set
      read (text(1:max(length, 1)), *, iostat=ios) stop_after_substeps
      if (status /= 0 .or. ios /= 0 .or. stop_after_substeps <= 0) then
         write (error_unit, '(3a)') 'tdek: error: ', stop_hook_variable, ' must be a positive integer (substeps)'
         error stop 2
      end if
   end subroutine read_stop_hook

   !> one SPH substep done: the test hook's stop request when its substep is reached
   subroutine signals_count_substep()
      substeps_seen = substeps_seen + 1
      if (stop_after_substeps > 0 .and. substeps_seen >= stop_after_substeps .and. received == 0) &
         received = int(sigterm)
   end subroutine signals_count_substep

   !> the signal number received so far (0: none)
   integer function signal_received()
      signal_received = received
   end function signal_received

   !> whether the test hook's substep has been reached
   logical function stop_hook_fired()
      stop_hook_fired = stop_after_substeps > 0 .and. substeps_seen >= stop_after_substeps
   end function stop_hook_fired

end module signals
